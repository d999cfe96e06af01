#pragma once
/// @file
/// Structural questions about a RobotModel's tree.

#include <string>
#include <vector>

#include "deimos/model/robot_model.h"

namespace deimos::model {

/// A serial chain that looks like an arm.
struct ChainSuggestion {
  int root_link = -1;
  int tip_link = -1;
  int dofs = 0;  ///< actuated (non-mimic) joints on the chain
};

/// Serial chains of at least `min_dofs` actuated joints between branch points of the tree.
/// A branch point is a link below which movement goes two or more ways (a torso carrying two
/// arms and a head, a palm carrying two fingers); a chain starts at a branch point (or the root)
/// and ends at the child of its last actuated joint. For the PR2 this gives
/// torso_lift_link -> r_wrist_roll_link and torso_lift_link -> l_wrist_roll_link (7 DOF each).
/// Chains that start at or below an accepted chain's tip (a hand's fingers) are left out.
std::vector<ChainSuggestion> SuggestArmChains(const RobotModel& model, int min_dofs = 4);

}  // namespace deimos::model
