#pragma once
/// @file
/// The robot alone in one world (`deimos eval` without `--worlds`): the scripted person's
/// demonstration sets per seed, skill models learned from them, and trials of each condition on
/// the same trial seeds (docs/learning.md, "Evaluation"):
///
/// - `embodied`: the skills of the demonstrations inside the robot (`per_object` episodes each);
/// - `hands-only`: the skills of free-hands demonstrations, the feet offset the best of a sweep
///   (a few runs of the first seed per offset);
/// - `heuristic`: base poses facing the edge, just clear of it (the embodied grasps);
/// - `efficiency`: the embodied skills learned from 1, 3 and 5 episodes per object;
/// - `rearranged`: the embodied skills run in another world (the rearranged kitchen).
///
/// Per condition: success per object and per complete run, failures by stage and reason, base
/// candidates, IK calls, planning time, speed. Deterministic for the seeds, whatever `jobs`.

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "deimos/act/evaluation.h"
#include "deimos/learn/learner.h"

namespace deimos::act {

/// Runs job(i) for every i in [0, count) exactly once, on `threads` threads.
void ParallelFor(int count, int threads, const std::function<void(int)>& job);

/// One condition: trials in `world` with a skill model per seed.
struct TrialCondition {
  std::string name, note;
  const sim::WorldModel* world = nullptr;
  std::vector<learn::SkillModel> skills;  ///< per seed
  BasePoses base_poses = BasePoses::kSkills;
};

/// One trial of a condition (`error`: it could not run).
struct ConditionTrial {
  int condition = 0, seed = 0;
  Trial trial;
  std::string error;
};

/// What a condition's trials come to.
struct ConditionSummary {
  std::string condition, note;
  int trials = 0, errors = 0, full = 0, collisions = 0;
  int objects = 0, successes = 0;
  std::map<std::string, std::pair<int, int>> per_object;  ///< object -> (successes, trials)
  std::map<std::string, int> failures;                    ///< "stage/reason" -> count
  double fetch_median = 0, fetch_p90 = 0, deliver_median = 0, deliver_p90 = 0;  ///< base candidates per object
  double ik_median = 0, ik_p90 = 0;                                             ///< IK calls per object
  double plan_p50 = 0, plan_p99 = 0;  ///< s per arm planning query
  int plan_queries = 0;
  double sim_per_object = 0, wall_per_object = 0;  ///< s, medians
  double real_time_factor = 0;                     ///< simulated over wall time, summed over trials
  double wall = 0;                                 ///< s the condition's trials took, all jobs together
};

/// The q-quantile of `v` (linear between neighbours; 0 when empty).
double Quantile(std::vector<double> v, double q);

struct ConditionSpec {
  int runs = 50, seeds = 3;
  std::uint64_t seed_base = 0;  ///< trial seeds (seed_base + seed + 1) * 100000 + run
  int jobs = 0;                 ///< trials at once (0: one per core)
  bool sleep = true;
  /// Called after each trial: (label, done, total).
  std::function<void(const std::string& label, int done, int total)> progress;
};

/// Runs every (condition in `which`, seed, run) of `spec` on its jobs; the same trial seeds for
/// every condition. `label` is what progress is told.
std::vector<ConditionTrial> RunConditions(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                          const std::vector<TrialCondition>& conditions, const std::vector<int>& which,
                                          const ConditionSpec& spec, const std::string& label);

/// Condition `index`'s trials among `trials`, summed up.
ConditionSummary Summarize(const TrialCondition& condition, int index, const std::vector<ConditionTrial>& trials);

/// One feet offset of hands-only's sweep.
struct SweepPoint {
  double feet_offset = 0;
  ConditionSummary summary;
};

/// The whole evaluation in one world.
struct WorldConditionsSpec {
  std::vector<std::string> conditions{"embodied", "hands-only", "heuristic", "efficiency", "rearranged"};
  ConditionSpec trials;
  int per_object = 10;                       ///< demonstration episodes per object
  std::vector<double> feet_offsets{0, 0.15, 0.25, 0.35};  ///< hands-only's sweep (m behind the eyes)
  int sweep_runs = 20;                        ///< runs of the first seed per offset
  std::filesystem::path work;                 ///< where the demonstration sets go (kept, reused)
  const sim::WorldModel* rearranged = nullptr;  ///< the rearranged condition's world
  /// Called when hands-only's sweep is done (before the reported conditions' trials).
  std::function<void(const std::vector<SweepPoint>&)> swept;
  /// Called as each reported condition's trials are done (its summary, its trials), in order.
  std::function<void(const ConditionSummary&, const std::vector<ConditionTrial>&)> done;
};

struct WorldConditions {
  std::vector<TrialCondition> conditions;  ///< every condition made, the sweep's too
  /// The reported ones: embodied, heuristic, embodied-1, -3, -5, rearranged, hands-only (those asked for).
  std::vector<int> main;
  std::vector<SweepPoint> sweep;           ///< hands-only's feet offsets
  std::vector<ConditionSummary> summaries; ///< per entry of `main`
  std::vector<ConditionTrial> trials;      ///< of the conditions in `main`
};

/// Evaluates `world` (its task) with the scripted person's demonstrations recorded there. Errors:
/// a condition that is not one of the five, rearranged without its world, a demonstration set
/// or a skill model that cannot be made.
Result<WorldConditions> EvaluateConditions(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                           const sim::WorldModel& world, const WorldConditionsSpec& spec);

}  // namespace deimos::act
