#pragma once
/// @file
/// The robot alone across worlds (`deimos eval --worlds ... --kitchens N`): per world,
/// demonstrations by the scripted person in that world, a skill model learned from them, and
/// trials of each condition on the same trial seeds:
///
/// - `embodied`: the skills of that world's own demonstrations;
/// - `transfer`: the skills of the first world's (by default the project's kitchen), no episode
///   from the world the trials run in;
/// - `heuristic`: base poses facing the edge, just clear of it (the grasps of the embodied skills).
///
/// Each world's and each condition's figures: success per object and per complete run (the
/// caller puts Wilson intervals on them), failures by stage and reason, base candidates, the
/// scripted person's own success in that world. Deterministic for the seeds, whatever `jobs`.

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "deimos/act/evaluation.h"
#include "deimos/learn/learner.h"
#include "deimos/session/demonstrations.h"

namespace deimos::act {

/// What learning needs of a robot: each arm's tool frame and hand, the torso DOF (from its profile).
learn::RobotKinematics KinematicsOf(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile);

/// Learning's options for `robot` with `world` as the given world: its task, stage, name and
/// content hash (learn::LearnOptions).
learn::LearnOptions LearnOptionsIn(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                   const sim::WorldModel& world);

/// The scripted person's demonstration set at `db` (session::GenerateDemos in `world`), recorded
/// when there is none yet: under `db`.part, renamed when whole, so that a run cut off half-way
/// leaves no set the next one would take for finished. Returns `db`.
Result<std::string> RecordDemoSet(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                  const sim::WorldModel& world, const std::filesystem::path& db,
                                  const session::DemoOptions& options);

struct WorldEvalSpec {
  std::vector<std::string> conditions{"embodied", "transfer", "heuristic"};
  int runs = 10;        ///< trials per seed, world and condition
  int seeds = 1;        ///< demonstration sets (and trial seeds) per world
  std::uint64_t seed_base = 0;
  int per_object = 10;  ///< demonstration episodes per object
  int jobs = 0;         ///< trials at once (0: one per core)
  bool sleep = true;    ///< sim::SimOptions::sleep in the trials
  /// Where the demonstration sets go, one folder per world (kept: a second evaluation reuses them).
  std::filesystem::path work;
  /// Called after each trial and before each demonstration set (label, done, total).
  std::function<void(const std::string& label, int done, int total)> progress;
};

/// A world of the evaluation: its model and the name it is reported under.
struct EvalWorld {
  std::string name;
  sim::WorldModel world;
};

/// One condition in one world.
struct ConditionResult {
  std::string world, condition;
  int runs = 0, full = 0;            ///< trials, trials with every object placed
  int objects = 0, successes = 0;    ///< object trials, successful ones
  int errors = 0;                    ///< trials that could not run (their messages in `failures`)
  std::map<std::string, std::pair<int, int>> per_object;  ///< object -> (successes, trials)
  std::map<std::string, int> failures;                    ///< "stage/reason" -> count
  std::vector<int> fetch_candidates, deliver_candidates;  ///< per object trial
  double sim_seconds = 0, wall_seconds = 0;               ///< summed over trials
  /// For a report's top view: the base poses tried (at most kMaxTried) and where the objects ended.
  std::vector<TriedPose> tried;
  std::vector<Eigen::Vector3d> ends;
  static constexpr size_t kMaxTried = 4000;
};

/// The scripted person in one world: its pick-and-places, how many it put on the target, and
/// what learning left out of them, by reason.
struct DemoResult {
  std::string world;
  int episodes = 0, placed = 0, learned = 0;
  std::map<std::string, int> left_out;
};

struct WorldEvaluation {
  std::vector<ConditionResult> results;  ///< world by world, conditions in the spec's order
  std::vector<DemoResult> demos;         ///< world by world
};

/// Evaluates every world (worlds[0] is the transfer condition's source). Errors: a condition
/// that is not one of the three, a world without a task, a demonstration set or a skill model
/// that cannot be made (naming the world).
Result<WorldEvaluation> EvaluateWorlds(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                       const std::vector<EvalWorld>& worlds, const WorldEvalSpec& spec);

/// The median of `v` (0 when empty).
double Median(std::vector<int> v);

}  // namespace deimos::act
