#pragma once
/// @file
/// RobotProfile: which joints and links of a robot are its base, torso, head, eyes, arms and
/// grippers, and how comfortable the mapping is. One JSON file per robot (docs/profiles.md);
/// nothing in the mapping code is specific to any robot.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/model/robot_model.h"

namespace deimos::embody {

struct GripperProfile {
  std::vector<int> dofs;           ///< model DOF indices the trigger drives
  std::vector<double> open, closed;  ///< positions per DOF (from the URDF limits)
  /// Where DOF `k` is at `closure` (0 open .. 1 closed).
  double At(size_t k, double closure) const { return open[k] + closure * (closed[k] - open[k]); }
};

struct ArmProfile {
  std::string name;             ///< e.g. "right"
  int hand = 1;                 ///< controller: 0 left, 1 right
  std::string root, tip;        ///< chain links
  RigidTransform X_TC = RigidTransform::Identity();  ///< tool centre in the tip frame
  GripperProfile gripper;
  std::vector<double> rest;     ///< rest posture, chain DOF order (filled by BodyMapping)
  std::vector<std::pair<std::string, double>> rest_by_joint;  ///< as written in the file
};

struct ComfortSettings {
  double torso_deadband = 0.01;       ///< m: eye-height changes below this do not move the torso
  double torso_time_constant = 0.25;  ///< s, smoothing of the torso
  double torso_max_speed = 0.15;      ///< m/s
  double base_yaw_time_constant = 0.2;  ///< s: the body turns after the head
  double head_time_constant = 0.03;   ///< s
  double reach_extension_max = 0.35;  ///< m beyond the hand along the controller's pointing direction
  double reach_extension_min = -0.10;
  double reach_speed = 0.4;           ///< m/s at full thumbstick
  double detach_position = 0.04;      ///< m: the gripper detaches beyond this residual ...
  double detach_orientation = 0.6;    ///< rad
  int detach_frames = 3;              ///< ... for this many frames in a row
  double reattach_position = 0.015;   ///< m: and comes back below this
  double reattach_orientation = 0.25; ///< rad
  /// ReachModel::kNearestFeasible: the hand this close to something to grasp must truly be
  /// reached (detach_* applies) ...
  double near_object = 0.2;           ///< m
  /// ... elsewhere the arm stays attached at the nearest pose it can take while that is within
  /// these of the hand, and reattaches below 3/4 of them.
  double follow_position = 0.3;       ///< m
  double follow_orientation = 1.6;    ///< rad
  /// ... and a hand that hangs at the person's side (at least `rest_drop` below their shoulder
  /// and within `rest_radius` of the vertical through it, in the person's own size) is at rest,
  /// not reaching: the arm stays attached at the nearest pose it can take however far that is
  /// (a robot's arm cannot hang where a person's hip is, inside its own body).
  double rest_drop = 0.3;             ///< m
  double rest_radius = 0.45;          ///< m
  /// Scaled arms: within this share of the person's calibrated arm length from the shoulder the
  /// hand is mapped 1:1; beyond it the rest of the person's reach is scaled onto the rest of the
  /// robot's.
  double scale_from = 0.6;
  double walk_speed = 0.6;            ///< m/s, thumbstick locomotion
  double snap_turn = 0.5236;          ///< rad per snap turn (30 degrees)
};

struct RobotProfile {
  std::string robot;  ///< the robot's URDF name it was written for
  std::filesystem::path source;
  std::vector<std::array<double, 2>> footprint;  ///< base outline in the base frame, m
  /// How far the base reaches forward of its frame (the footprint's largest x), or `guess`
  /// (m) for a profile without a footprint.
  double BaseFront(double guess = 0.3) const {
    if (footprint.empty()) return guess;
    double front = footprint[0][0];
    for (const auto& xy : footprint) front = std::max(front, xy[0]);
    return front;
  }
  /// The base walks with the thumbstick (robots a person should not drag around the room, or
  /// rooms smaller than the world) instead of following where the person stands.
  bool locomotion = false;
  /// The base stays where it is (an arm bolted to a table): the person walks, the robot does
  /// not; their walking moves only their own view and hands (a hand walked out of reach detaches).
  bool fixed_base = false;
  int torso_dof = -1;                ///< prismatic torso DOF, or -1
  int head_pan_dof = -1, head_tilt_dof = -1;
  int eye_link = -1;                 ///< the camera the person looks through
  std::vector<ArmProfile> arms;
  /// Links whose collision geometry is an envelope for planners, not a body (TIAGo's safety
  /// boxes round its hands): the simulation leaves it out.
  std::vector<std::string> envelopes;
  ComfortSettings comfort;
};

/// Reads a profile and checks it against `robot`: every joint and link it names must exist,
/// torso/head/gripper joints must be DOFs, rest postures within limits. Errors name the file
/// and the field: `pr2.json: arms[0].tip: robot 'pr2' has no link 'r_wrist'`.
Result<RobotProfile> LoadProfile(const std::filesystem::path& path, const model::RobotModel& robot);
/// The same from JSON text (`source` names it in messages).
Result<RobotProfile> ParseProfile(const std::string& json, const std::filesystem::path& source,
                                  const model::RobotModel& robot);

}  // namespace deimos::embody
