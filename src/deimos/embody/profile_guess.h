#pragma once
/// @file
/// A robot profile proposed from the URDF alone (`deimos profile`, docs/profiles.md): the arms
/// (serial chains of four or more revolute joints from a branch of the tree to a wrist), their
/// grippers (the joints below the wrist; open and closed from where the fingers are at each
/// limit), the torso lift (a vertical prismatic joint above the arms), the head (a pan and a
/// tilt joint off the arms' paths) with its camera, the base (mobile when it has wheels or
/// casters), envelope links and a rest posture. It asks nothing: every choice comes with how
/// sure it is and why, and the result is checked by ParseProfile like a written profile.

#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/model/robot_model.h"

namespace deimos::embody {

/// One choice of the proposal.
struct ProfileFinding {
  std::string part;        ///< "arm right", "gripper right", "torso", "head", "eye", "base", "rest", ...
  std::string choice;      ///< what was chosen, e.g. "torso_lift_link -> r_wrist_roll_link (7 joints)"
  std::string confidence;  ///< "sure", "likely" or "guess"
  std::string why;         ///< the evidence, e.g. "7 revolute joints in series; named right"
};

struct ProposedProfile {
  std::string json;  ///< the profile file's text (docs/profiles.md)
  std::vector<ProfileFinding> findings;
};

/// Proposes a profile for `robot`. An error when it has no arm (no serial chain of four or more
/// revolute joints), naming the robot and what it has instead.
Result<ProposedProfile> ProposeProfile(const model::RobotModel& robot);

}  // namespace deimos::embody
