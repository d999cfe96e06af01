#pragma once
/// @file
/// Trials of the robot alone: one run = the whole task with the objects scattered by the seed,
/// executed, then judged from the simulation (docs/learning.md): per object success is at rest
/// on the target surface, upright (tilt < 20°; a lying object is not judged for tilt), within
/// 5 cm of its target, released, every gripper at least 0.1 m away, still after 1 s.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "deimos/act/executor.h"
#include "deimos/embody/profile.h"
#include "deimos/sim/world.h"

namespace deimos::act {

struct TrialSpec {
  std::uint64_t seed = 1;
  double jitter = 0.10;  ///< m the objects move from their spawn poses (and a random yaw when upright)
  ExecutorOptions options;
  std::string record;       ///< episode store to record the run into ("" none)
  double max_seconds = 400; ///< simulated time before the run is cut off
  bool sleep = true;        ///< sim::SimOptions::sleep: ticks in which nothing can happen are not stepped
};

struct ObjectOutcome {
  std::string object;
  bool success = false;
  std::string stage, reason;  ///< of a failure: "fetch"/"deliver", and why
  int fetch_candidates = 0, deliver_candidates = 0;
  int ik_calls = 0;
  std::vector<double> plan_seconds;
  double sim_seconds = 0, wall_seconds = 0;
  double distance = 0;  ///< m from its target at the end
  double tilt = 0;      ///< rad
  Eigen::Vector3d end = Eigen::Vector3d::Zero();  ///< where it ended (world)
};

/// A base pose the robot tried (for the report's top view).
struct TriedPose {
  std::string object, stage;
  double x = 0, y = 0, yaw = 0;
  bool accepted = false;
};

struct Trial {
  std::uint64_t seed = 0;
  std::vector<ObjectOutcome> objects;
  bool full = false;  ///< every object succeeded
  double sim_seconds = 0, wall_seconds = 0;
  double slept = 0;  ///< fraction of the physics steps not simulated (sim::SimOptions::sleep)
  std::int64_t episode = 0;  ///< when recorded
  std::vector<ActEvent> events;
  std::vector<TriedPose> tried;
  int collisions = 0;
  long collision_checks = 0;
};

/// Runs one trial. Errors: a world without a task, a skill model that does not fit (see
/// Executor::Create), a store that cannot be opened.
Result<Trial> RunTrial(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                       const sim::WorldModel& world, const learn::SkillModel& skills, const TrialSpec& spec);

/// The 95 % Wilson score interval of k successes in n trials.
std::pair<double, double> Wilson(int k, int n);

}  // namespace deimos::act
