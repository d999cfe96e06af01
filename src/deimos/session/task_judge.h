#pragma once
/// @file
/// Whether a world's task is done, judged from the simulation alone (never from what a person
/// or the robot says): per object, at rest on the task's target surface, within 5 cm of its
/// place, upright (tilt < 20°; an object that lies, a spoon, is not judged for tilt), released,
/// every gripper at least 0.1 m away, still. `deimos eval` judges its runs so; a task game
/// judges a person's episode the same way.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "deimos/session/session.h"

namespace deimos::session {

struct PlacementVerdict {
  std::string object;
  bool placed = false;  ///< every condition holds
  /// The first condition that does not: "not released", "placed_out_of_place" (on another
  /// surface, or more than 5 cm from its place), "tipped_over", "gripper_too_close",
  /// "still_moving"; empty when placed.
  std::string reason;
  double distance = 0;  ///< m, from its place (in the surface's plane)
  double tilt = 0;      ///< rad, from how it stood at its spawn
  Eigen::Vector3d end = Eigen::Vector3d::Zero();  ///< where it is (world)
};

/// How `place` (one of the session's world's task places) stands now.
PlacementVerdict JudgePlacement(const Session& session, const sim::Placement& place);

/// Every place of the session's world's task, in the task's order; empty without a task.
std::vector<PlacementVerdict> JudgeTask(const Session& session);

}  // namespace deimos::session
