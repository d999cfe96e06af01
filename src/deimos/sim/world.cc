#include "deimos/sim/world.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/model/urdf_loader.h"

namespace deimos::sim {

namespace fs = std::filesystem;
using nlohmann::json;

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
  auto load = [&](const std::string& field, const json& v) -> Result<std::shared_ptr<const model::RobotModel>> {
    if (!v.is_string()) return field_error(field, "expected a file name");
    fs::path urdf = v.get<std::string>();
    if (urdf.is_relative()) urdf = path.parent_path() / urdf;
    auto m = model::LoadUrdfFile(urdf, options, diagnostics);
    if (!m.ok()) return field_error(field, m.error().message);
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
  return w;
}

}  // namespace deimos::sim
