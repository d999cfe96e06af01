#pragma once
/// @file
/// Motion planning for the robot alone: the base along a collision-free path on the floor
/// (sim/base_path.h), an arm with OMPL's RRTConnect (our forward kinematics and the
/// simulation's collision geometry as the validity check, then shortcutting), and time scaling
/// of either into per-tick commands within the URDF's velocity limits. Deterministic for a given seed: the planner's
/// sampler and random generator are seeded, its nearest neighbours are exact, and it stops
/// after a number of iterations (a wall-clock budget only stops one that would fail anyway).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/kinematics/chain.h"
#include "deimos/sim/base_path.h"
#include "deimos/sim/collision_checker.h"

namespace deimos::act {

using sim::BasePlan;
using sim::BasePlanOptions;
using sim::Describe;
using sim::Obstacles;
using sim::PlanBase;

struct ArmPlanOptions {
  int max_iterations = 4000;  ///< RRTConnect iterations
  double time_budget = 2.0;   ///< s of wall time, a safety net only
  double resolution = 0.03;   ///< rad (or m) between checks along a motion, per DOF
  int shortcuts = 40;         ///< shortcutting attempts
  std::uint64_t seed = 1;
};

struct ArmPlan {
  std::vector<std::vector<double>> path;  ///< chain configurations, start .. goal
  bool direct = false;  ///< the straight motion was free: no search
  long checks = 0;
  double seconds = 0;   ///< planning wall time
};

/// A collision-free motion of `chain` from its configuration in `q` (the model configuration;
/// the other joints stay) to `goal` (chain order), the base at X_WB. Errors: start or goal
/// collides (naming the link and what it touches), no path found.
Result<ArmPlan> PlanArm(sim::CollisionChecker& checker, const kinematics::KinematicChain& chain,
                        const RigidTransform& X_WB, std::span<const double> q, std::span<const double> goal,
                        const Obstacles& obstacles, const ArmPlanOptions& options = {});

/// Speeds of the base, which a URDF does not limit.
struct BaseLimits {
  double speed = 0.5;       ///< m/s
  double turn_speed = 0.8;  ///< rad/s
};

/// One tick's command.
struct Waypoint {
  RigidTransform X_WB = RigidTransform::Identity();
  std::vector<double> q;  ///< model configuration
};

/// Appends the ticks that move from `from` to each of `path` in turn (q linear, base linear in
/// x, y, yaw), every DOF and the base within `fraction` of its velocity limit (the URDF's;
/// DOFs without one at 1 rad/s or 0.1 m/s). The first tick is one step after `from`.
void TimeScale(const model::RobotModel& robot, const Waypoint& from, std::span<const Waypoint> path, double dt,
               const BaseLimits& base, std::vector<Waypoint>& out, double fraction = 0.9);

}  // namespace deimos::act
