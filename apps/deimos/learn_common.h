#pragma once
/// @file
/// What demos, learn, act and eval share: the robot, its profile and the world, loaded once.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "deimos/act/evaluation.h"
#include "deimos/embody/profile.h"
#include "deimos/learn/learner.h"
#include "deimos/sim/kitchen_generator.h"
#include "deimos/sim/world.h"

namespace deimos::app {

struct ModelArgs {
  std::filesystem::path world, robot, profile;
  std::vector<std::filesystem::path> package_path;
};

struct Loaded {
  std::filesystem::path world_path, robot_path, profile_path;
  std::shared_ptr<const model::RobotModel> robot;
  embody::RobotProfile profile;
  sim::WorldModel world;
  std::vector<std::filesystem::path> package_path;
};

void AddModelArgs(CLI::App& cmd, ModelArgs& args);
/// Loads robot, profile and world (defaults: the project's PR2 in its kitchen). Errors: what
/// failed to load, a world without a task.
Result<Loaded> LoadAll(const ModelArgs& args);
/// Learning's options for the loaded robot in the loaded world (the given world: its task, stage,
/// name and content hash; the package path to load the worlds other episodes were recorded in).
learn::LearnOptions LearnOptionsFor(const Loaded& loaded);
std::vector<std::string> SplitList(const std::string& s);

using act::ObjectOutcome;
using act::TrialSpec;
inline Result<act::Trial> RunTrial(const Loaded& l, const learn::SkillModel& skills, const TrialSpec& spec) {
  return act::RunTrial(l.robot, l.profile, l.world, skills, spec);
}
/// A trial as JSON (docs/benchmarks.md: the fields of `deimos act --json` and eval's trials).
Json TrialJson(const act::Trial& t);
/// `success` of `trials` as eval's JSON writes a rate: {success, trials, rate, wilson95: [lower, upper]}.
Json RateJson(int success, int trials);

/// The kitchen of `options.seed` written into `dir` (with the project's textures and objects) and
/// loaded back as a session loads a world; `made`, if given, says what it is. Errors: the
/// generator's, a file that could not be written, the world that does not load.
Result<sim::WorldModel> MakeKitchen(const sim::KitchenOptions& options, const std::filesystem::path& dir,
                                    sim::GeneratedKitchen* made = nullptr);

/// `deimos eval --worlds ... --kitchens N`: the evaluation across worlds (act/world_evaluation.h).
struct WorldsEvalArgs {
  ModelArgs model;  ///< the robot, and the first world (the transfer condition's source)
  std::vector<std::filesystem::path> worlds;
  int kitchens = 0;  ///< generated kitchens, seeds seed_base + 1 .. seed_base + kitchens
  std::string conditions = "embodied,transfer,heuristic";
  int runs = 10, seeds = 1, jobs = 0, per_object = 10;
  std::uint64_t seed_base = 0;
  std::string work;
  std::string report;  ///< an HTML report: a row per world and condition, a top view per world
  bool json = false, no_sleep = false;
  bool quiet = false;  ///< print nothing on stdout (a bench prints its own table from `rows`)
};
/// Runs it and prints it (or its JSON lines); `rows`, if given, gets every per world and pooled
/// line's JSON as --json prints them.
int RunEvalWorlds(const WorldsEvalArgs& args, std::vector<Json>* rows = nullptr);
struct BenchArgs;
/// `deimos bench act`'s table across worlds: a row per world and the pools, beside the published
/// figure of the lab's own kitchen (the IAI kitchen from `shared` when it is there).
int BenchActWorlds(const BenchArgs& args, const std::filesystem::path& shared);

void AddLearnCommands(CLI::App& app);
void AddEvalCommand(CLI::App& app);

}  // namespace deimos::app
