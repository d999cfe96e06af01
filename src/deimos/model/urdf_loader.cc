#include "deimos/model/urdf_loader.h"

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <unordered_map>

#include "deimos/model/resource_resolver.h"

namespace deimos::model {

namespace fs = std::filesystem;

namespace {

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// ---------------------------------------------------------------------------------------------
// urdfdom console capture: console_bridge has one global handler, so parsing is serialised.

class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    messages.emplace_back(level, text);
  }
  std::vector<std::pair<console_bridge::LogLevel, std::string>> messages;
};

std::mutex& UrdfdomMutex() {
  static std::mutex m;
  return m;
}

urdf::ModelInterfaceSharedPtr ParseWithUrdfdom(const std::string& xml, const std::string& file,
                                               Diagnostics& diagnostics, bool& had_error) {
  std::lock_guard lock(UrdfdomMutex());
  CaptureHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    handler.messages.emplace_back(console_bridge::CONSOLE_BRIDGE_LOG_ERROR, e.what());
  }
  console_bridge::restorePreviousOutputHandler();
  had_error = false;
  std::vector<std::string> seen;  // urdfdom repeats some messages; report each once
  for (auto& [level, text] : handler.messages) {
    std::string t = text;
    if (std::find(seen.begin(), seen.end(), t) != seen.end()) continue;
    seen.push_back(t);
    while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      diagnostics.Error(file, 0, "urdfdom: " + t);
      had_error = true;
    } else if (level == console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      diagnostics.Warning(file, 0, "urdfdom: " + t);
    }
  }
  if (!model && !had_error) {
    diagnostics.Error(file, 0, "urdfdom could not parse the file");
    had_error = true;
  }
  return model;
}

// ---------------------------------------------------------------------------------------------
// Pre-pass over the XML: what urdfdom does not check, with line numbers.

struct NumericAttribute {
  const char* element;
  const char* attribute;
  int count;
};

constexpr NumericAttribute kNumeric[] = {
    {"origin", "xyz", 3},          {"origin", "rpy", 3},
    {"axis", "xyz", 3},            {"limit", "lower", 1},
    {"limit", "upper", 1},         {"limit", "effort", 1},
    {"limit", "velocity", 1},      {"mass", "value", 1},
    {"inertia", "ixx", 1},         {"inertia", "ixy", 1},
    {"inertia", "ixz", 1},         {"inertia", "iyy", 1},
    {"inertia", "iyz", 1},         {"inertia", "izz", 1},
    {"box", "size", 3},            {"cylinder", "radius", 1},
    {"cylinder", "length", 1},     {"sphere", "radius", 1},
    {"mesh", "scale", 3},          {"color", "rgba", 4},
    {"mimic", "multiplier", 1},    {"mimic", "offset", 1},
    {"dynamics", "damping", 1},    {"dynamics", "friction", 1},
    {"safety_controller", "soft_lower_limit", 1}, {"safety_controller", "soft_upper_limit", 1},
    {"safety_controller", "k_position", 1},       {"safety_controller", "k_velocity", 1},
    {"calibration", "rising", 1},  {"calibration", "falling", 1},
    {"calibration", "reference_position", 1},
};

struct PrePass {
  std::string robot_name;
  std::vector<TopologyLink> links;
  std::vector<TopologyJoint> joints;
  std::unordered_map<std::string, int> resource_line;  // mesh/texture URI -> first line
  std::set<std::string> fixed_with_mimic;              // fixed joints whose <mimic> is ignored
};

void CheckNumbers(const tinyxml2::XMLElement* element, const std::string& file, Diagnostics& d) {
  for (const NumericAttribute& n : kNumeric) {
    if (std::strcmp(element->Name(), n.element) != 0) continue;
    const char* value = element->Attribute(n.attribute);
    if (!value) continue;
    std::istringstream tokens{std::string(value)};
    std::string token;
    int count = 0;
    bool bad = false;
    while (tokens >> token && !bad) {
      ++count;
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      std::string where = std::string("<") + n.element + "> attribute " + n.attribute + "=\"" + value + "\"";
      if (end == token.c_str() || *end != '\0') {
        d.Error(file, element->GetLineNum(), where + ": " + Quote(token) + " is not a number");
        bad = true;
      } else if (!std::isfinite(v)) {
        d.Error(file, element->GetLineNum(), where + ": " + Quote(token) + " is not a finite number");
        bad = true;
      }
    }
    if (!bad && count != n.count) {
      d.Error(file, element->GetLineNum(),
              std::string("<") + n.element + "> attribute " + n.attribute + "=\"" + value + "\" has " +
                  std::to_string(count) + (count == 1 ? " number" : " numbers") + ", expected " +
                  std::to_string(n.count));
    }
  }
  for (const tinyxml2::XMLElement* c = element->FirstChildElement(); c; c = c->NextSiblingElement()) {
    CheckNumbers(c, file, d);
  }
}

void CollectResources(const tinyxml2::XMLElement* element, PrePass& out) {
  const char* name = element->Name();
  if (std::strcmp(name, "mesh") == 0 || std::strcmp(name, "texture") == 0) {
    if (const char* f = element->Attribute("filename")) out.resource_line.emplace(f, element->GetLineNum());
  }
  for (const tinyxml2::XMLElement* c = element->FirstChildElement(); c; c = c->NextSiblingElement()) {
    CollectResources(c, out);
  }
}

std::string XmlErrorText(const tinyxml2::XMLDocument& doc) {
  switch (doc.ErrorID()) {
    case tinyxml2::XML_ERROR_EMPTY_DOCUMENT: return "the file is empty";
    case tinyxml2::XML_ERROR_MISMATCHED_ELEMENT: return "malformed XML: this element is not closed properly (its closing tag is missing or does not match)";
    case tinyxml2::XML_ERROR_PARSING_ATTRIBUTE: return "malformed XML: an attribute is malformed";
    case tinyxml2::XML_ERROR_PARSING_ELEMENT: return "malformed XML: an element is not closed";
    case tinyxml2::XML_ERROR_PARSING_COMMENT: return "malformed XML: a comment is not closed";
    default: return std::string("malformed XML (") + doc.ErrorName() + ")";
  }
}

bool RunPrePass(const std::string& xml, const std::string& file, PrePass& out, Diagnostics& d) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    d.Error(file, doc.ErrorLineNum(), XmlErrorText(doc));
    return false;
  }
  const tinyxml2::XMLElement* robot = doc.RootElement();
  if (!robot) {
    d.Error(file, 0, "the file has no root element");
    return false;
  }
  if (std::strcmp(robot->Name(), "robot") != 0) {
    d.Error(file, robot->GetLineNum(), std::string("the root element is <") + robot->Name() + ">, expected <robot>");
    return false;
  }
  const char* robot_name = robot->Attribute("name");
  if (!robot_name || !*robot_name) {
    d.Error(file, robot->GetLineNum(), "<robot> has no name attribute");
    return false;
  }
  out.robot_name = robot_name;
  bool ok = true;
  for (const tinyxml2::XMLElement* e = robot->FirstChildElement(); e; e = e->NextSiblingElement()) {
    const std::string tag = e->Name();
    const int line = e->GetLineNum();
    if (tag != "link" && tag != "joint" && tag != "material") continue;  // gazebo, transmission ...
    const char* name = e->Attribute("name");
    if (!name || !*name) {
      d.Error(file, line, "<" + tag + "> has no name attribute");
      ok = false;
      continue;
    }
    const size_t before = d.entries().size();
    CheckNumbers(e, file, d);
    if (d.entries().size() != before) ok = false;
    CollectResources(e, out);
    if (tag == "link") {
      out.links.push_back({name, line});
    } else if (tag == "joint") {
      TopologyJoint j{name, "", "", "", line};
      const char* type = e->Attribute("type");
      static const char* kTypes[] = {"fixed", "revolute", "continuous", "prismatic", "planar", "floating"};
      if (!type) {
        d.Error(file, line, "joint " + Quote(name) + " has no type");
        ok = false;
      } else if (std::none_of(std::begin(kTypes), std::end(kTypes),
                              [&](const char* t) { return std::strcmp(t, type) == 0; })) {
        d.Error(file, line, "joint " + Quote(name) + " has unknown type " + Quote(type) +
                                " (expected fixed, revolute, continuous, prismatic, planar or floating)");
        ok = false;
      }
      if (auto* p = e->FirstChildElement("parent")) j.parent = p->Attribute("link") ? p->Attribute("link") : "";
      if (auto* c = e->FirstChildElement("child")) j.child = c->Attribute("link") ? c->Attribute("link") : "";
      if (auto* m = e->FirstChildElement("mimic"); m && type && std::strcmp(type, "fixed") == 0) {
        // Reduced models made by fixing joints of a full model keep their <mimic> elements.
        const char* leader = m->Attribute("joint");
        d.Repaired(file, m->GetLineNum(),
                   "joint " + Quote(name) + " is fixed but has a <mimic>" + (leader ? " of " + Quote(leader) : std::string()),
                   "the mimic is ignored");
        out.fixed_with_mimic.insert(name);
      } else if (m) {
        j.mimic = m->Attribute("joint") ? m->Attribute("joint") : "";
        if (j.mimic.empty()) {
          d.Error(file, m->GetLineNum(), "joint " + Quote(name) + ": <mimic> has no joint attribute");
          ok = false;
        }
      }
      const bool needs_limits = type && (std::strcmp(type, "revolute") == 0 || std::strcmp(type, "prismatic") == 0);
      if (needs_limits && !e->FirstChildElement("limit")) {
        d.Error(file, line, "joint " + Quote(name) + " is " + type + " but has no <limit>");
        ok = false;
      }
      out.joints.push_back(std::move(j));
    }
  }
  if (!ok) return false;
  return CheckTopology(out.links, out.joints, file, d);
}

// ---------------------------------------------------------------------------------------------
// urdfdom model -> builder.

RigidTransform ToTransform(const urdf::Pose& p) {
  return MakeTransform({p.position.x, p.position.y, p.position.z}, p.rotation.x, p.rotation.y,
                       p.rotation.z, p.rotation.w);
}

Geometry ToGeometry(const urdf::Geometry& g) {
  Geometry out;
  switch (g.type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(g);
      out.type = GeometryType::kBox;
      out.box_size = {b.dim.x, b.dim.y, b.dim.z};
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(g);
      out.type = GeometryType::kCylinder;
      out.radius = c.radius;
      out.length = c.length;
      break;
    }
    case urdf::Geometry::SPHERE:
      out.type = GeometryType::kSphere;
      out.radius = static_cast<const urdf::Sphere&>(g).radius;
      break;
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(g);
      out.type = GeometryType::kMesh;
      out.mesh_uri = m.filename;
      out.mesh_scale = {m.scale.x, m.scale.y, m.scale.z};
      break;
    }
  }
  return out;
}

JointType ToJointType(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return JointType::kRevolute;
    case urdf::Joint::CONTINUOUS: return JointType::kContinuous;
    case urdf::Joint::PRISMATIC: return JointType::kPrismatic;
    case urdf::Joint::PLANAR: return JointType::kPlanar;
    case urdf::Joint::FLOATING: return JointType::kFloating;
    default: return JointType::kFixed;
  }
}

// Resolves every mesh and texture; each missing file is reported once, naming the first link
// that uses it.
void ResolveResources(std::vector<LinkSpec>& links, const fs::path& base_dir, const UrdfLoadOptions& options,
                      const PrePass& pre, const std::string& file, Diagnostics& d) {
  const ResourceResolver resolver(options.package_path);
  std::map<std::string, Result<fs::path>> cache;
  std::map<std::string, std::vector<std::string>> missing_users;  // uri -> links
  std::vector<std::string> missing_order;
  auto resolve = [&](const std::string& uri, const std::string& link, bool& missing) -> fs::path {
    auto it = cache.find(uri);
    if (it == cache.end()) {
      std::string odd;
      const std::string normalized = NormalizeUri(uri, &odd);
      if (!odd.empty()) {  // what the ROS resolvers tolerate, said once per URI
        auto line = pre.resource_line.find(uri);
        d.Repaired(file, line == pre.resource_line.end() ? 0 : line->second,
                   "link " + Quote(link) + ": resource URI " + Quote(uri) + " has " + odd, "read as " + Quote(normalized));
      }
      it = cache.emplace(uri, resolver.Resolve(uri, base_dir)).first;
    }
    missing = !it->second.ok();
    if (!missing) return it->second.value();
    auto& users = missing_users[uri];
    if (users.empty()) missing_order.push_back(uri);
    if (std::find(users.begin(), users.end(), link) == users.end()) users.push_back(link);
    return {};
  };
  for (LinkSpec& link : links) {
    auto geometry = [&](Geometry& g) {
      if (g.type == GeometryType::kMesh) g.mesh_path = resolve(g.mesh_uri, link.name, g.missing);
    };
    for (Visual& v : link.visuals) {
      geometry(v.geometry);
      if (v.material && !v.material->texture_uri.empty()) {
        v.material->texture_path = resolve(v.material->texture_uri, link.name, v.material->texture_missing);
      }
    }
    for (Collision& c : link.collisions) geometry(c.geometry);
  }
  for (const std::string& uri : missing_order) {
    const auto& users = missing_users[uri];
    auto line = pre.resource_line.find(uri);
    std::string text = "link " + Quote(users.front()) + ": " + Quote(uri) + " not found: " +
                       cache.at(uri).error().message;
    if (users.size() > 1) text += " (also used by " + std::to_string(users.size() - 1) + " other links)";
    text += options.strict ? "" : "; the link keeps its frame, this geometry is left out";
    d.Report(options.strict ? Severity::kError : Severity::kWarning, file,
             line == pre.resource_line.end() ? 0 : line->second, text);
  }
}

// urdfdom reads XML with TinyXML, the pre-pass with tinyxml2; they decode malformed entities
// and byte sequences differently, so a name can come out differently in the two.
std::string NameMismatch(const std::string& what, const std::string& name) {
  return what + " name " + Quote(name) + " is read differently by urdfdom (it holds a malformed entity or "
         "character); use plain names";
}

}  // namespace

Result<std::shared_ptr<const RobotModel>> LoadUrdfString(std::string_view xml_view, const fs::path& source,
                                                         const UrdfLoadOptions& options, Diagnostics& diagnostics) {
  const std::string file = source.string();
  const std::string xml(xml_view);
  Diagnostics local;
  auto fail = [&]() -> Result<std::shared_ptr<const RobotModel>> {
    diagnostics.Merge(local);
    return InvalidInput(local.ErrorText());
  };

  PrePass pre;
  if (!RunPrePass(xml, file, pre, local)) return fail();

  bool urdfdom_error = false;
  urdf::ModelInterfaceSharedPtr parsed = ParseWithUrdfdom(xml, file, local, urdfdom_error);
  if (urdfdom_error) return fail();

  RobotModelBuilder builder(parsed->getName(), source);
  for (const TopologyLink& tl : pre.links) {
    urdf::LinkConstSharedPtr l = parsed->getLink(tl.name);
    if (!l) {
      local.Error(file, tl.line, NameMismatch("link", tl.name));
      return fail();
    }
    LinkSpec spec;
    spec.name = tl.name;
    spec.source_line = tl.line;
    if (l->inertial) {
      const urdf::Inertial& in = *l->inertial;
      Inertial inertial;
      inertial.X_LC = ToTransform(in.origin);
      inertial.mass = in.mass;
      inertial.I_CC << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      spec.inertial = inertial;
    }
    for (const urdf::VisualSharedPtr& v : l->visual_array) {
      if (!v || !v->geometry) continue;
      Visual visual;
      visual.name = v->name;
      visual.X_LG = ToTransform(v->origin);
      visual.geometry = ToGeometry(*v->geometry);
      if (v->material) {
        Material m;
        m.name = v->material->name;
        const urdf::Color& c = v->material->color;
        m.rgba = {c.r, c.g, c.b, c.a};
        m.has_color = c.r != 0 || c.g != 0 || c.b != 0 || c.a != 0;
        if (!m.has_color) m.rgba = Material().rgba;
        m.texture_uri = v->material->texture_filename;
        visual.material = m;
      }
      spec.visuals.push_back(std::move(visual));
    }
    for (const urdf::CollisionSharedPtr& c : l->collision_array) {
      if (!c || !c->geometry) continue;
      spec.collisions.push_back({c->name, ToTransform(c->origin), ToGeometry(*c->geometry)});
    }
    builder.AddLink(std::move(spec));
  }
  for (const TopologyJoint& tj : pre.joints) {
    urdf::JointConstSharedPtr j = parsed->getJoint(tj.name);
    if (!j) {
      local.Error(file, tj.line, NameMismatch("joint", tj.name));
      return fail();
    }
    JointSpec spec;
    spec.name = tj.name;
    spec.source_line = tj.line;
    spec.type = ToJointType(j->type);
    spec.parent = j->parent_link_name;
    spec.child = j->child_link_name;
    spec.X_PJ = ToTransform(j->parent_to_joint_origin_transform);
    spec.axis = {j->axis.x, j->axis.y, j->axis.z};
    if (j->limits) {
      spec.limits.lower = j->limits->lower;
      spec.limits.upper = j->limits->upper;
      spec.limits.effort = j->limits->effort;
      spec.limits.velocity = j->limits->velocity;
    }
    if (j->dynamics) spec.dynamics = {j->dynamics->damping, j->dynamics->friction, true};
    if (j->mimic && !pre.fixed_with_mimic.count(j->name)) {
      spec.mimic_joint = j->mimic->joint_name;
      spec.mimic_multiplier = j->mimic->multiplier;
      spec.mimic_offset = j->mimic->offset;
    }
    builder.AddJoint(std::move(spec));
  }
  if (options.resolve_resources) {
    ResolveResources(builder.links(), source.parent_path(), options, pre, file, local);
    if (local.has_errors()) return fail();
  }
  auto model = std::move(builder).Build(local);
  diagnostics.Merge(local);
  return model;
}

Result<std::shared_ptr<const RobotModel>> LoadUrdfFile(const fs::path& path, const UrdfLoadOptions& options,
                                                       Diagnostics& diagnostics) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || fs::is_directory(path, ec)) {
    const std::string why = fs::exists(path, ec) ? "cannot read it" : "no such file";
    diagnostics.Error(path.string(), 0, why);
    return Error{ErrorCode::kNotFound, path.string() + ": " + why};
  }
  std::ostringstream text;
  text << in.rdbuf();
  return LoadUrdfString(text.str(), path, options, diagnostics);
}

}  // namespace deimos::model
