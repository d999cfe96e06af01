#pragma once
/// @file
/// Plumbing shared by the `deimos` subcommands.

#include <CLI/CLI.hpp>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "deimos/common/diagnostics.h"
#include "deimos/embody/mapping.h"
#include "deimos/model/robot_model.h"

namespace deimos::app {

using Json = nlohmann::ordered_json;

/// Options every command that reads a robot takes.
struct RobotArgs {
  std::filesystem::path urdf;
  std::vector<std::filesystem::path> package_path;
  bool strict = false;
};

/// Adds ROBOT.urdf, --package-path and --strict to `cmd`.
void AddRobotArgs(CLI::App& cmd, RobotArgs& args);

/// How the person drives the robot, for the commands that run a session (serve, sim).
struct MappingArgs {
  bool locomotion = false;
  std::string reach = "nearest";  ///< the reach model: nearest (ours) or strict (the 2020 reference's)
  bool scaled_arms = false;
};

/// Adds --locomotion, --reach and --scaled-arms to `cmd`.
void AddMappingArgs(CLI::App& cmd, MappingArgs& args);

/// Sets the base mode, the reach model and the arm scaling `args` ask for.
void ApplyMappingArgs(const MappingArgs& args, embody::MappingOptions& options);

/// "reach nearest, arms 1:1": for the line a command prints when it starts.
std::string Describe(const MappingArgs& args);

/// Loads the robot; diagnostics go to `diagnostics`. On failure returns nullptr.
std::shared_ptr<const model::RobotModel> LoadRobot(const RobotArgs& args, Diagnostics& diagnostics);

/// Parses `JOINT=VALUE` items into a configuration (zero configuration, clamped, elsewhere).
/// @returns an error message naming the bad item, or nullopt.
std::optional<std::string> ApplyPose(const model::RobotModel& robot, const std::vector<std::string>& items,
                                     std::vector<double>& q);

/// Diagnostics as a JSON array of {severity, message, file, line}.
Json DiagnosticsJson(const Diagnostics& diagnostics);

/// `../shared` beside the repository this binary was built from (or DEIMOS_SHARED_DIR, or
/// `override_dir` when not empty). Empty when it cannot be found.
std::filesystem::path FindSharedDir(const std::filesystem::path& override_dir);

/// Where the project's own models live (robots/, worlds/, profiles/): DEIMOS_DATA_DIR, the
/// install prefix's share/deimos, the repository this binary sits in, or the source directory.
std::filesystem::path DataDir();

/// The exit code a command hands back through CLI11 (0 ok, 1 failed, 2 usage).
struct ExitCode {
  int code;
};

void AddInspectCommand(CLI::App& app);
void AddProfileCommand(CLI::App& app);
void AddSimplifyCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddExportCommand(CLI::App& app);
void AddSimCommand(CLI::App& app);
void AddServeCommand(CLI::App& app);
void AddEpisodesCommand(CLI::App& app);
void AddWorldCommand(CLI::App& app);

/// deimos serve for `deimos episodes replay`: the episode's robot in `world`, recording paused,
/// printing the replay page's address (serve_command.cc).
int ServeReplay(const std::string& db, std::int64_t episode, const std::filesystem::path& robot,
                const std::filesystem::path& profile, const std::filesystem::path& world, int port);

}  // namespace deimos::app
