#include "cli_common.h"

#include <cstdlib>
#include <unistd.h>

#include "deimos/model/resource_resolver.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::app {

namespace fs = std::filesystem;

void AddRobotArgs(CLI::App& cmd, RobotArgs& args) {
  cmd.add_option("robot", args.urdf, "URDF file of the robot")->required();
  cmd.add_option("--package-path", args.package_path,
                 "folder to look up package:// URIs in (repeatable; then DEIMOS_PACKAGE_PATH, ROS_PACKAGE_PATH)");
  cmd.add_flag("--strict", args.strict, "missing meshes and textures are errors");
}

void AddMappingArgs(CLI::App& cmd, MappingArgs& args) {
  cmd.add_flag("--locomotion", args.locomotion, "thumbstick locomotion instead of following the headset");
  cmd.add_option("--reach", args.reach,
                 "the reach model: nearest (default: the arm stays on the hand as near as it can, detaching near "
                 "something to grasp where it cannot go) or strict (the 2020 reference: detach wherever the arm cannot "
                 "reach the hand)")
      ->check(CLI::IsMember({"nearest", "strict"}));
  cmd.add_flag("--scaled-arms", args.scaled_arms,
               "scale the person's reach beyond a comfortable distance onto the robot's (default 1:1)");
}

void ApplyMappingArgs(const MappingArgs& args, embody::MappingOptions& options) {
  options.base = args.locomotion ? embody::BaseMode::kLocomotion : embody::BaseMode::kFollowHeadset;
  options.reach = args.reach == "strict" ? embody::ReachModel::kStrict : embody::ReachModel::kNearestFeasible;
  options.scaled_arms = args.scaled_arms;
}

std::string Describe(const MappingArgs& args) {
  return "reach " + args.reach + (args.scaled_arms ? ", arms scaled" : ", arms 1:1");
}

std::shared_ptr<const model::RobotModel> LoadRobot(const RobotArgs& args, Diagnostics& diagnostics) {
  model::UrdfLoadOptions options;
  options.package_path = model::PackageSearchPath(args.package_path);
  options.strict = args.strict;
  auto result = model::LoadUrdfFile(args.urdf, options, diagnostics);
  if (!result.ok()) return nullptr;
  return std::move(result).value();
}

std::optional<std::string> ApplyPose(const model::RobotModel& robot, const std::vector<std::string>& items,
                                     std::vector<double>& q) {
  for (const std::string& item : items) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos) return "--pose '" + item + "': expected JOINT=VALUE";
    const std::string name = item.substr(0, eq);
    const std::string value = item.substr(eq + 1);
    int index = -1;
    for (int i = 0; i < robot.num_dofs(); ++i) {
      if (robot.dofs()[i].name == name) index = i;
    }
    if (index < 0) {
      auto joint = robot.FindJoint(name);
      if (joint && robot.joint(*joint).mimic) {
        return "--pose '" + item + "': joint '" + name + "' is a mimic joint; set its leader '" +
               robot.joint(robot.joint(*joint).mimic->leader).name + "'";
      }
      return "--pose '" + item + "': '" + name + "' is not a degree of freedom of '" + robot.name() + "'";
    }
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !std::isfinite(v)) {
      return "--pose '" + item + "': '" + value + "' is not a finite number";
    }
    q[index] = v;
  }
  return std::nullopt;
}

Json DiagnosticsJson(const Diagnostics& diagnostics) {
  Json out = Json::array();
  for (const Diagnostic& d : diagnostics.entries()) {
    Json j = {{"severity", std::string(ToString(d.severity))}, {"message", d.message}, {"file", d.file}, {"line", d.line}};
    if (!d.repair.empty()) j["repair"] = d.repair;
    out.push_back(std::move(j));
  }
  return out;
}

fs::path DataDir() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("DEIMOS_DATA_DIR")) candidates.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / "../share/deimos");  // installed
    candidates.push_back(exe.parent_path() / "../..");            // build/bin/deimos in the repository
  }
  candidates.push_back(fs::path(DEIMOS_SOURCE_DIR));
  for (const fs::path& c : candidates) {
    if (fs::is_regular_file(c / "robots/pr2/pr2.urdf", ec)) return fs::weakly_canonical(c, ec);
  }
  return fs::path(DEIMOS_SOURCE_DIR);
}

fs::path FindSharedDir(const fs::path& override_dir) {
  std::vector<fs::path> candidates;
  if (!override_dir.empty()) candidates.push_back(override_dir);
  if (const char* env = std::getenv("DEIMOS_SHARED_DIR")) candidates.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / "../../../shared");  // build/bin/deimos
  candidates.push_back(fs::path(DEIMOS_SOURCE_DIR) / "../shared");
  for (const fs::path& c : candidates) {
    if (fs::is_directory(c / "robots", ec)) return fs::weakly_canonical(c, ec);
  }
  return {};
}

}  // namespace deimos::app
