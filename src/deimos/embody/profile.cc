#include "deimos/embody/profile.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace deimos::embody {

namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(std::string file, const model::RobotModel& robot) : file_(std::move(file)), robot_(robot) {}
  std::string error;

  bool Fail(const std::string& field, const std::string& text) {
    if (error.empty()) error = file_ + ": " + field + ": " + text;
    return false;
  }
  bool Number(const json& j, const std::string& field, double& out) {
    if (!j.is_number()) return Fail(field, "expected a number");
    out = j.get<double>();
    if (!std::isfinite(out)) return Fail(field, "not a finite number");
    return true;
  }
  bool String(const json& j, const std::string& field, std::string& out) {
    if (!j.is_string()) return Fail(field, "expected a string");
    out = j.get<std::string>();
    return true;
  }
  bool Link(const json& j, const std::string& field, int& out, std::string* name = nullptr) {
    std::string s;
    if (!String(j, field, s)) return false;
    auto l = robot_.FindLink(s);
    if (!l) return Fail(field, "robot '" + robot_.name() + "' has no link '" + s + "'");
    out = *l;
    if (name) *name = s;
    return true;
  }
  bool Dof(const json& j, const std::string& field, int& out) {
    std::string s;
    if (!String(j, field, s)) return false;
    auto joint = robot_.FindJoint(s);
    if (!joint) return Fail(field, "robot '" + robot_.name() + "' has no joint '" + s + "'");
    auto dof = robot_.FindDof(s);
    if (!dof) return Fail(field, "joint '" + s + "' is not a degree of freedom (fixed or mimic)");
    out = *dof;
    return true;
  }
  bool Object(const json& j, const std::string& field) {
    return j.is_object() || Fail(field, "expected an object");
  }
  // The member `key` of an object, or null when it is absent (never inserts, never throws).
  static const json& Member(const json& j, const char* key) {
    static const json kNull;
    auto it = j.find(key);
    return it == j.end() ? kNull : *it;
  }
  // An optional string member that must be one of `allowed` when present.
  bool Choice(const json& j, const char* key, const std::string& field, std::initializer_list<const char*> allowed,
              std::string& out) {
    const json& v = Member(j, key);
    if (v.is_null()) return true;
    std::string s, list;
    for (const char* a : allowed) list += std::string(list.empty() ? "" : " or ") + "\"" + a + "\"";
    if (!v.is_string()) return Fail(field, "expected " + list);
    s = v.get<std::string>();
    for (const char* a : allowed) {
      if (s == a) {
        out = s;
        return true;
      }
    }
    return Fail(field, "expected " + list + ", not \"" + s + "\"");
  }
  bool Vector3(const json& j, const std::string& field, Eigen::Vector3d& out) {
    if (!j.is_array() || j.size() != 3) return Fail(field, "expected [x, y, z]");
    for (int i = 0; i < 3; ++i) {
      if (!Number(j[i], field + "[" + std::to_string(i) + "]", out(i))) return false;
    }
    return true;
  }
  const model::RobotModel& robot() const { return robot_; }

 private:
  std::string file_;
  const model::RobotModel& robot_;
};

}  // namespace

Result<RobotProfile> ParseProfile(const std::string& text, const std::filesystem::path& source,
                                  const model::RobotModel& robot) {
  const std::string file = source.string();
  json parsed;
  try {
    parsed = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers too large
    return InvalidInput(file + ": not valid JSON: " + e.what());
  }
  if (!parsed.is_object()) return InvalidInput(file + ": expected a JSON object");
  const json& j = parsed;  // read only: operator[] on a const object never inserts a member
  Reader r(file, robot);
  RobotProfile p;
  p.source = source;
  auto fail = [&]() -> Result<RobotProfile> { return InvalidInput(r.error); };
  static const char* kKnown[] = {"robot", "base", "torso", "head", "arms", "envelopes", "comfort", "$comment"};
  for (const auto& item : j.items()) {
    const std::string& key = item.key();  // not a structured binding: clang 14 cannot capture those
    if (std::find_if(std::begin(kKnown), std::end(kKnown), [&](const char* k) { return key == k; }) == std::end(kKnown)) {
      r.Fail(key, "unknown field (known: robot, base, torso, head, arms, envelopes, comfort)");
      return fail();
    }
  }
  if (j.contains("robot") && !r.String(j["robot"], "robot", p.robot)) return fail();
  if (j.contains("base")) {
    const json& b = j["base"];
    if (!r.Object(b, "base")) return fail();
    if (b.contains("footprint")) {
      if (!b["footprint"].is_array() || b["footprint"].size() < 3) {
        r.Fail("base.footprint", "expected at least 3 [x, y] points");
        return fail();
      }
      for (size_t i = 0; i < b["footprint"].size(); ++i) {
        const json& pt = b["footprint"][i];
        const std::string f = "base.footprint[" + std::to_string(i) + "]";
        std::array<double, 2> xy{};
        if (!pt.is_array() || pt.size() != 2) {
          r.Fail(f, "expected [x, y]");
          return fail();
        }
        if (!r.Number(pt[0], f, xy[0]) || !r.Number(pt[1], f, xy[1])) return fail();
        p.footprint.push_back(xy);
      }
    }
    std::string mode;
    if (!r.Choice(b, "mode", "base.mode", {"follow_headset", "locomotion", "fixed"}, mode)) return fail();
    p.locomotion = mode == "locomotion";
    p.fixed_base = mode == "fixed";
  }
  if (j.contains("torso") &&
      (!r.Object(j["torso"], "torso") || !r.Dof(Reader::Member(j["torso"], "joint"), "torso.joint", p.torso_dof))) {
    return fail();
  }
  if (j.contains("head")) {
    const json& h = j["head"];
    if (!r.Object(h, "head")) return fail();
    if (h.contains("pan") && !r.Dof(h["pan"], "head.pan", p.head_pan_dof)) return fail();
    if (h.contains("tilt") && !r.Dof(h["tilt"], "head.tilt", p.head_tilt_dof)) return fail();
    if (!h.contains("eye_link")) {
      r.Fail("head.eye_link", "missing (the link the person looks through)");
      return fail();
    }
    if (!r.Link(h["eye_link"], "head.eye_link", p.eye_link)) return fail();
  } else {
    r.Fail("head", "missing (at least head.eye_link)");
    return fail();
  }
  if (j.contains("arms")) {
    if (!j["arms"].is_array()) {
      r.Fail("arms", "expected an array");
      return fail();
    }
    for (size_t a = 0; a < j["arms"].size(); ++a) {
      const json& aj = j["arms"][a];
      const std::string f = "arms[" + std::to_string(a) + "]";
      ArmProfile arm;
      if (!r.Object(aj, f)) return fail();
      if (!r.String(Reader::Member(aj, "name"), f + ".name", arm.name)) return fail();
      std::string hand;
      if (!r.Choice(aj, "hand", f + ".hand", {"left", "right"}, hand)) return fail();
      if (hand.empty()) {
        r.Fail(f + ".hand", "missing (\"left\" or \"right\")");
        return fail();
      }
      arm.hand = hand == "left" ? 0 : 1;
      int root = -1, tip = -1;
      if (!r.Link(Reader::Member(aj, "root"), f + ".root", root, &arm.root)) return fail();
      if (!r.Link(Reader::Member(aj, "tip"), f + ".tip", tip, &arm.tip)) return fail();
      if (!robot.JointPath(root, tip)) {
        r.Fail(f + ".tip", "link '" + arm.tip + "' is not below '" + arm.root + "'");
        return fail();
      }
      if (aj.contains("tool_offset")) {
        Eigen::Vector3d xyz = Eigen::Vector3d::Zero(), rpy = Eigen::Vector3d::Zero();
        const json& t = aj["tool_offset"];
        if (!r.Object(t, f + ".tool_offset")) return fail();
        if (t.contains("xyz") && !r.Vector3(t["xyz"], f + ".tool_offset.xyz", xyz)) return fail();
        if (t.contains("rpy") && !r.Vector3(t["rpy"], f + ".tool_offset.rpy", rpy)) return fail();
        arm.X_TC = MakeTransformRpy(xyz, rpy);
      }
      if (aj.contains("gripper")) {
        const json& g = aj["gripper"];
        if (!r.Object(g, f + ".gripper")) return fail();
        std::string open = "upper", closed = "lower";  // which URDF limit is open and which closed
        if (!r.Choice(g, "open", f + ".gripper.open", {"upper", "lower"}, open) ||
            !r.Choice(g, "closed", f + ".gripper.closed", {"upper", "lower"}, closed)) {
          return fail();
        }
        if (!g.contains("joints") || !g["joints"].is_array() || g["joints"].empty()) {
          r.Fail(f + ".gripper.joints", "expected a non-empty array of joint names");
          return fail();
        }
        for (size_t k = 0; k < g["joints"].size(); ++k) {
          int dof = -1;
          if (!r.Dof(g["joints"][k], f + ".gripper.joints[" + std::to_string(k) + "]", dof)) return fail();
          const model::Dof& d = robot.dofs()[dof];
          if (!d.bounded) {
            r.Fail(f + ".gripper.joints[" + std::to_string(k) + "]", "joint '" + d.name + "' has no limits to open and close between");
            return fail();
          }
          arm.gripper.dofs.push_back(dof);
          arm.gripper.open.push_back(open == "upper" ? d.upper : d.lower);
          arm.gripper.closed.push_back(closed == "upper" ? d.upper : d.lower);
        }
      }
      if (aj.contains("rest")) {
        if (!aj["rest"].is_object()) {
          r.Fail(f + ".rest", "expected {joint: position}");
          return fail();
        }
        for (const auto& [name, value] : aj["rest"].items()) {
          int dof = -1;
          double v = 0;
          if (!r.Dof(json(name), f + ".rest." + name, dof) || !r.Number(value, f + ".rest." + name, v)) return fail();
          const model::Dof& d = robot.dofs()[dof];
          if (d.bounded && (v < d.lower || v > d.upper)) {
            std::ostringstream s;
            s << v << " is outside the limits [" << d.lower << ", " << d.upper << "]";
            r.Fail(f + ".rest." + name, s.str());
            return fail();
          }
          arm.rest_by_joint.emplace_back(name, v);
        }
      }
      p.arms.push_back(std::move(arm));
    }
  }
  if (j.contains("envelopes")) {
    if (!j["envelopes"].is_array()) {
      r.Fail("envelopes", "expected an array of link names");
      return fail();
    }
    for (size_t i = 0; i < j["envelopes"].size(); ++i) {
      int link = -1;
      std::string name;
      if (!r.Link(j["envelopes"][i], "envelopes[" + std::to_string(i) + "]", link, &name)) return fail();
      p.envelopes.push_back(name);
    }
  }
  if (j.contains("comfort")) {
    if (!r.Object(j["comfort"], "comfort")) return fail();
    ComfortSettings& c = p.comfort;
    const std::pair<const char*, double*> fields[] = {
        {"torso_deadband", &c.torso_deadband},       {"torso_time_constant", &c.torso_time_constant},
        {"torso_max_speed", &c.torso_max_speed},     {"base_yaw_time_constant", &c.base_yaw_time_constant},
        {"head_time_constant", &c.head_time_constant}, {"reach_extension_max", &c.reach_extension_max},
        {"reach_extension_min", &c.reach_extension_min}, {"reach_speed", &c.reach_speed},
        {"detach_position", &c.detach_position},     {"detach_orientation", &c.detach_orientation},
        {"reattach_position", &c.reattach_position}, {"reattach_orientation", &c.reattach_orientation},
        {"walk_speed", &c.walk_speed},               {"snap_turn", &c.snap_turn},
        {"near_object", &c.near_object},             {"follow_position", &c.follow_position},
        {"follow_orientation", &c.follow_orientation}, {"rest_drop", &c.rest_drop},
        {"rest_radius", &c.rest_radius},             {"scale_from", &c.scale_from}};
    for (const auto& item : j["comfort"].items()) {
      const std::string& key = item.key();  // not structured bindings: clang 14 cannot capture those
      const auto& value = item.value();
      if (key == "detach_frames") {
        double v;
        if (!r.Number(value, "comfort.detach_frames", v)) return fail();
        c.detach_frames = std::max(1, static_cast<int>(v));
        continue;
      }
      auto it = std::find_if(std::begin(fields), std::end(fields), [&](const auto& f) { return key == f.first; });
      if (it == std::end(fields)) {
        r.Fail("comfort." + key, "unknown setting");
        return fail();
      }
      if (!r.Number(value, "comfort." + key, *it->second)) return fail();
      if (*it->second < 0 && key != "reach_extension_min") {
        r.Fail("comfort." + key, "must not be negative");
        return fail();
      }
      if (key == "scale_from" && c.scale_from >= 1) {
        r.Fail("comfort.scale_from", "must be below 1 (a share of the person's arm length)");
        return fail();
      }
    }
  }
  return p;
}

Result<RobotProfile> LoadProfile(const std::filesystem::path& path, const model::RobotModel& robot) {
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot read the profile");
  std::stringstream text;
  text << in.rdbuf();
  return ParseProfile(text.str(), path, robot);
}

}  // namespace deimos::embody
