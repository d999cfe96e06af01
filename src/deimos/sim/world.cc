#include "deimos/sim/world.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/model/resource_resolver.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// 64-bit FNV-1a, continued from `h` over `bytes`.
std::uint64_t Fnv1a(std::string_view bytes, std::uint64_t h = 14695981039346656037ull) {
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string Hex(std::uint64_t h) {
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return out;
}

}  // namespace

Result<WorldModel> LoadWorld(const fs::path& path, const std::vector<fs::path>& package_path, Diagnostics& diagnostics,
                             const FurniturePreparer& prepare) {
  const std::string file = path.string();
  model::UrdfLoadOptions options;
  options.package_path = package_path;
  if (path.extension() == ".urdf") {  // furniture alone
    auto m = model::LoadUrdfFile(path, options, diagnostics);
    if (!m.ok()) return m.error();
    WorldModel w;
    w.source = path;
    w.name = (*m)->name();
    w.furniture = *m;
    w.floor = true;
    w.content_hash = Hex(Fnv1a(ReadAll(path)));
    if (prepare) {
      auto prepared = prepare(w.furniture, diagnostics);
      if (!prepared.ok()) return prepared.error();
      w.furniture = *prepared;
    }
    return w;
  }
  std::ifstream in(path);
  if (!in) return NotFound(file + ": cannot read the world file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseWorld(text.str(), path, package_path, diagnostics, prepare);
}

Result<WorldModel> ParseWorld(const std::string& text, const fs::path& path, const std::vector<fs::path>& package_path,
                              Diagnostics& diagnostics, const FurniturePreparer& prepare) {
  const std::string file = path.string();
  model::UrdfLoadOptions options;
  options.package_path = package_path;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers too large
    return InvalidInput(file + ": not valid JSON: " + e.what());
  }
  auto field_error = [&](const std::string& field, const std::string& why) { return InvalidInput(file + ": " + field + ": " + why); };
  auto vec3 = [](const json& v, Eigen::Vector3d& out) -> bool {  // [x, y, z], finite
    if (!v.is_array() || v.size() != 3) return false;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) return false;
      out(i) = v[i].get<double>();
    }
    return out.allFinite();
  };
  std::uint64_t hash = Fnv1a(text);
  auto load = [&](const std::string& field, const json& v) -> Result<std::shared_ptr<const model::RobotModel>> {
    if (!v.is_string()) return field_error(field, "expected a file name");
    const std::string name = v.get<std::string>();
    fs::path urdf = name;
    if (name.find("://") != std::string::npos) {
      auto found = model::ResourceResolver(model::PackageSearchPath(package_path)).Resolve(name, path.parent_path());
      if (!found.ok()) return field_error(field, found.error().message);
      urdf = *found;
    } else if (urdf.is_relative()) {
      urdf = path.parent_path() / urdf;
    }
    auto m = model::LoadUrdfFile(urdf, options, diagnostics);
    if (!m.ok()) return field_error(field, m.error().message);
    hash = Fnv1a(ReadAll(urdf), hash);
    return *m;
  };
  if (!j.is_object()) return InvalidInput(file + ": expected a JSON object (name, furniture, robot_start, floor, objects)");
  WorldModel w;
  w.source = path;
  if (j.contains("name") && !j["name"].is_string()) return field_error("name", "expected a string");
  w.name = j.value("name", path.stem().string());
  if (!j.contains("furniture")) return field_error("furniture", "missing (the furniture URDF)");
  auto furniture = load("furniture", j["furniture"]);
  if (!furniture.ok()) return furniture.error();
  w.furniture = *furniture;
  if (prepare) {
    auto prepared = prepare(w.furniture, diagnostics);
    if (!prepared.ok()) return field_error("furniture", prepared.error().message);
    w.furniture = *prepared;
  }
  if (j.contains("floor")) {
    if (!j["floor"].is_boolean()) return field_error("floor", "expected true or false");
    w.floor = j["floor"].get<bool>();
  }
  if (j.contains("robot_start")) {
    const json& start = j["robot_start"];
    if (!start.is_object()) return field_error("robot_start", "expected {\"xyz\": [x, y, z], \"yaw\": radians}");
    Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
    if (!vec3(start.value("xyz", json::array({0, 0, 0})), xyz)) {
      return field_error("robot_start.xyz", "expected [x, y, z]");
    }
    if (start.contains("yaw") && !(start["yaw"].is_number() && std::isfinite(start["yaw"].get<double>()))) {
      return field_error("robot_start.yaw", "expected a number (radians)");
    }
    const double yaw = start.value("yaw", 0.0);
    w.X_WB_start = MakeTransformRpy(Eigen::Vector3d(xyz.x(), xyz.y(), 0), Eigen::Vector3d(0, 0, yaw));
  }
  if (j.contains("objects")) {
    if (!j["objects"].is_array()) return field_error("objects", "expected an array");
    for (size_t i = 0; i < j["objects"].size(); ++i) {
      const json& o = j["objects"][i];
      const std::string f = "objects[" + std::to_string(i) + "]";
      if (!o.is_object()) return field_error(f, "expected {\"name\", \"urdf\", \"spawn\"}");
      WorldObject obj;
      if (!o.contains("name") || !o["name"].is_string()) return field_error(f + ".name", "expected a string");
      obj.name = o["name"];
      for (const WorldObject& other : w.objects) {
        if (other.name == obj.name) return field_error(f + ".name", "'" + obj.name + "' is used twice");
      }
      auto m = load(f + ".urdf", o.value("urdf", json()));
      if (!m.ok()) return m.error();
      if ((*m)->num_links() != 1) return field_error(f + ".urdf", "an object is one link (this one has " +
                                                                     std::to_string((*m)->num_links()) + ")");
      obj.model = *m;
      Eigen::Vector3d xyz = Eigen::Vector3d::Zero(), rpy = Eigen::Vector3d::Zero();
      const json spawn = o.value("spawn", json::object());
      if (!spawn.is_object()) return field_error(f + ".spawn", "expected {\"xyz\": [x, y, z], \"rpy\": [r, p, y]}");
      if (spawn.contains("xyz") && !vec3(spawn["xyz"], xyz)) return field_error(f + ".spawn.xyz", "expected [x, y, z]");
      if (spawn.contains("rpy") && !vec3(spawn["rpy"], rpy)) return field_error(f + ".spawn.rpy", "expected [r, p, y]");
      obj.X_WO_spawn = MakeTransformRpy(xyz, rpy);
      w.objects.push_back(std::move(obj));
    }
  }
  if (j.contains("task")) {
    const json& t = j["task"];
    if (!t.is_object()) return field_error("task", "expected {\"name\", \"from\", \"to\", \"places\"}");
    Task task;
    task.name = t.value("name", json("task")).is_string() ? t.value("name", std::string("task")) : "task";
    auto number = [](const json& v, double& out) {
      if (!v.is_number() || !std::isfinite(v.get<double>())) return false;
      out = v.get<double>();
      return true;
    };
    auto surface = [&](const std::string& f, Surface& s) -> Status {
      if (!t.contains(f) || !t[f].is_object()) {
        return field_error("task." + f, "expected {\"link\", \"edge\": {\"xyz\", \"yaw\"}, \"depth\", \"width\"}");
      }
      const json& v = t[f];
      if (!v.contains("link") || !v["link"].is_string()) return field_error("task." + f + ".link", "expected a link name");
      s.link = v["link"];
      if (!w.furniture->FindLink(s.link)) {
        return field_error("task." + f + ".link", "the furniture has no link '" + s.link + "'");
      }
      Eigen::Vector3d xyz;
      double yaw = 0;
      const json edge = v.value("edge", json());
      if (!edge.is_object() || !vec3(edge.value("xyz", json()), xyz)) {
        return field_error("task." + f + ".edge.xyz", "expected [x, y, z] (the middle of the working edge, on top)");
      }
      if (!number(edge.value("yaw", json(0.0)), yaw)) return field_error("task." + f + ".edge.yaw", "expected radians");
      s.X_WF = MakeTransformRpy(xyz, Eigen::Vector3d(0, 0, yaw));
      if (!number(v.value("depth", json()), s.depth) || s.depth <= 0) {
        return field_error("task." + f + ".depth", "expected a positive number (m)");
      }
      if (!number(v.value("width", json()), s.width) || s.width <= 0) {
        return field_error("task." + f + ".width", "expected a positive number (m)");
      }
      return {};
    };
    if (Status st = surface("from", task.from); !st.ok()) return st.error();
    if (Status st = surface("to", task.to); !st.ok()) return st.error();
    if (!t.contains("places") || !t["places"].is_array() || t["places"].empty()) {
      return field_error("task.places", "expected an array of {\"object\", \"xy\", \"yaw\"}");
    }
    for (size_t i = 0; i < t["places"].size(); ++i) {
      const json& p = t["places"][i];
      const std::string f = "task.places[" + std::to_string(i) + "]";
      if (!p.is_object() || !p.contains("object") || !p["object"].is_string()) return field_error(f + ".object", "expected an object name");
      Placement place;
      place.object = p["object"];
      if (w.FindObject(place.object) < 0) return field_error(f + ".object", "the world has no object '" + place.object + "'");
      if (task.PlaceOf(place.object)) return field_error(f + ".object", "'" + place.object + "' is placed twice");
      const json xy = p.value("xy", json());
      double x = 0, y = 0, yaw = 0;
      if (!xy.is_array() || xy.size() != 2 || !number(xy[0], x) || !number(xy[1], y)) {
        return field_error(f + ".xy", "expected [x, y] in the target surface's frame");
      }
      if (!number(p.value("yaw", json(0.0)), yaw)) return field_error(f + ".yaw", "expected radians");
      if (p.contains("upright") && !p["upright"].is_boolean()) return field_error(f + ".upright", "expected true or false");
      place.upright = p.value("upright", true);
      place.X_FO = MakeTransformRpy(Eigen::Vector3d(x, y, 0), Eigen::Vector3d(0, 0, yaw));
      task.places.push_back(std::move(place));
    }
    w.task = std::move(task);
  }
  w.content_hash = Hex(hash);
  return w;
}

const Placement* Task::PlaceOf(const std::string& object) const {
  for (const Placement& p : places) {
    if (p.object == object) return &p;
  }
  return nullptr;
}

int WorldModel::FindObject(const std::string& name) const {
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace deimos::sim
