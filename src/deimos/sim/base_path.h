#pragma once
/// @file
/// A collision-free path of the robot's base on the floor, with the robot's other joints held:
/// what the robot alone drives (act's executor) and where the scripted person walks (a person
/// inside the robot walks round the island, not through it). The simulation's own collision
/// geometry is the check (CollisionChecker). Deterministic: a grid search, no sampling.

#include <span>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/sim/collision_checker.h"

namespace deimos::sim {

struct BasePlanOptions {
  double grid = 0.05;        ///< m, cell of the floor grid searched
  int max_cells = 40000;     ///< cells expanded before giving up
  double step = 0.02;        ///< m between checks along a segment
  double yaw_step = 0.04;    ///< rad between checks along a segment
  double backoff_max = 0.6;  ///< m the base backs out (from the start) or in (to the goal) straight
};

struct BasePlan {
  std::vector<RigidTransform> path;  ///< from .. to, each segment straight (x, y and yaw linear)
  long checks = 0;
  double seconds = 0;  ///< planning wall time
};

/// What a motion (of the base, or of an arm: act's planning) must not touch, and with what.
struct Obstacles {
  HeldObject held;          ///< moves with its gripper
  std::vector<int> ignore;  ///< objects the motion may touch (the one being grasped)
  double margin = 0.02;     ///< m of clearance
};

/// A path of the base (with the robot's other joints at `q`) from `from` to `to`: straight if
/// that is free, else backing out, turning to the goal's heading, an A* search on the floor
/// grid and shortcutting. Errors: the goal collides (naming what it touches), the base cannot
/// turn near its start, no path within max_cells.
Result<BasePlan> PlanBase(CollisionChecker& checker, const RigidTransform& from, const RigidTransform& to,
                          std::span<const double> q, const Obstacles& obstacles, const BasePlanOptions& options = {});

/// True when the base moves from `from` to `to` along the straight segment (x, y and yaw
/// linear, checked every options.step and options.yaw_step) touching nothing.
bool BaseMotionFree(CollisionChecker& checker, const RigidTransform& from, const RigidTransform& to,
                    std::span<const double> q, const Obstacles& obstacles, const BasePlanOptions& options = {});

/// "name touches other" for an error message.
std::string Describe(const SimModel& model, const Collision& c);

}  // namespace deimos::sim
