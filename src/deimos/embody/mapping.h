#pragma once
/// @file
/// The person-to-robot body mapping: each frame, what the person's headset and hands do
/// becomes what the robot's body does, within the robot's limits.
///
/// Frames (ROS convention, metres, radians): W the world, S the person's stage (the floor of
/// the room; WebXR `local-floor` converted to z-up by the client adapter), H the headset, G a
/// controller's grip, B the robot's base (root link), T an arm's tip, C its tool centre.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/embody/profile.h"
#include "deimos/kinematics/chain.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/kinematics/ik.h"

namespace deimos::embody {

/// One hand controller, as the client sends it.
struct ControllerInput {
  bool connected = false;
  RigidTransform X_SG = RigidTransform::Identity();  ///< grip pose in the stage; x points forward
  double trigger = 0;   ///< 0 open .. 1 squeezed
  double grip = 0;      ///< 0 .. 1
  Eigen::Vector2d thumbstick = Eigen::Vector2d::Zero();  ///< x right, y forward, -1 .. 1
  bool button_a = false;  ///< A / X: push the gripper further out
  bool button_b = false;  ///< B / Y: pull it back
  bool thumbstick_press = false;
};

/// Everything the person does in one frame.
struct OperatorInput {
  double time = 0;  ///< s, monotonic
  bool headset_connected = true;
  RigidTransform X_SH = RigidTransform::Identity();  ///< headset (eyes) in the stage; x forward, z up
  std::array<ControllerInput, 2> hands;              ///< 0 left, 1 right
  bool reset_arms = false;  ///< back to the rest posture
  bool calibrate = false;   ///< the person stands upright, arms forward
};

/// When an arm that cannot put its tool centre on the hand counts as detached.
enum class ReachModel {
  /// The 2020 reference: whenever the residual passes `detach_*` (ComfortSettings).
  kStrict,
  /// Near something to grasp (the points of interest given to Step()) as strictly; elsewhere the
  /// arm stays attached at the nearest pose it can take while that is within `follow_*` of the
  /// hand (the client draws the hand's ghost), so resting or carrying close to the body is no
  /// detach. Both judge the same tracking; they differ in the verdict and in what follows from
  /// it (a detach searches at once for a configuration to refold to).
  kNearestFeasible,
};

/// Why an arm detached (and, while it stays detached, why it still is).
enum class DetachReason {
  kNone,
  kBeyondReach,  ///< the hand is further from the shoulder than the arm stretched is long
  kNearObject,   ///< near something to grasp, no configuration puts the tool centre on the hand
  kOffTheArm,    ///< elsewhere, the hand is further than `follow_*` from any pose the arm can take
  kRefolding,    ///< the arm can reach the hand only in another configuration, and is moving there
  kTooFast,      ///< the arm reaches the hand, but its joints at their URDF speeds fall behind it
};
std::string_view ToString(DetachReason reason);

enum class BaseMode {
  kFollowHeadset,  ///< the base is where the person stands (the 2020 reference)
  kLocomotion,     ///< thumbstick walking and snap turns on top of room-scale motion
};

struct MappingOptions {
  BaseMode base = BaseMode::kFollowHeadset;
  /// Map the person's horizontal arm reach onto the robot's (after calibration) instead of 1:1;
  /// heights stay 1:1.
  bool scaled_arms = false;
  /// A robot much smaller or larger than the person (its standing eye height and the person's
  /// calibrated one further apart than `kBodyScaleRange`): after calibration the person's
  /// stage is scaled by their ratio, so the person's eyes are at the robot's camera height when
  /// standing upright and the hands move in proportion (the client scales the view the same
  /// way). Off, or for a robot near the person's size: 1:1.
  bool scaled_body = true;
  /// Each part can be switched off; it then holds its rest (or last) position.
  bool follow_torso = true;  ///< the torso keeps the robot's eyes at the person's
  bool follow_head = true;   ///< the head turns and tilts with the headset
  bool follow_arms = true;   ///< the arms follow the controllers (grippers follow the triggers regardless)
  std::string ik_solver = "deimos";
  ReachModel reach = ReachModel::kNearestFeasible;
  /// The robot's base pose in the world when the stage origin is at the person's feet.
  RigidTransform X_WS = RigidTransform::Identity();
};

struct ArmOutput {
  bool attached = true;
  kinematics::IkStatus ik_status = kinematics::IkStatus::kConverged;
  double position_error = 0, orientation_error = 0;  ///< of the tool centre, m / rad
  RigidTransform X_WC_target = RigidTransform::Identity();  ///< where the person's hand puts the tool
  double reach_extension = 0;  ///< m
  double gripper = 0;          ///< 0 open .. 1 closed
  /// The hand within `comfort.near_object` of a point of interest: the arm must truly be on it.
  bool near_object = false;
  DetachReason reason = DetachReason::kNone;  ///< while detached
  /// The hand at rest by the person's side (ComfortSettings::rest_drop, rest_radius) and not
  /// near something to grasp: the nearest model keeps the arm attached however far it is.
  bool resting = false;
  /// The person's hand that drives the arm (0 left, 1 right): the profile's, or for a robot
  /// with one arm the one the person chose (A or X pressed on the free hand takes the arm).
  int hand = 1;
};

enum class EventType { kDetached, kReattached, kJointAtLimit, kCalibrationDone, kArmReset };
std::string_view ToString(EventType type);

struct Event {
  EventType type;
  double time = 0;
  int arm = -1;         ///< for arm events
  int dof = -1;         ///< for kJointAtLimit
  double value = 0;     ///< kJointAtLimit: the limit; kCalibrationDone: the eye height
  double value2 = 0;    ///< kCalibrationDone: the arm length
  DetachReason reason = DetachReason::kNone;  ///< kDetached: why
};

struct HapticRequest {
  int hand = 0;
  double intensity = 0;  ///< 0 .. 1
  double duration = 0;   ///< s
};

/// What the robot does this frame.
struct BodyOutput {
  double time = 0;
  RigidTransform X_WB = RigidTransform::Identity();
  std::vector<double> q;  ///< full model configuration, within limits (mimic joints follow)
  std::vector<ArmOutput> arms;
  std::vector<Event> events;  ///< this frame's only
  std::vector<HapticRequest> haptics;
  /// The scale of the person's stage (1: 1:1): the robot's standing eye height over the
  /// person's, once calibrated (MappingOptions::scaled_body), about the point on the stage's
  /// floor where the person stood then (stage frame; so calibrating moves no one sideways).
  /// A point p of the stage is the robot's at body_centre + body_scale * (p - body_centre).
  double body_scale = 1;
  Eigen::Vector2d body_centre = Eigen::Vector2d::Zero();
};

/// Robot and person this close in size (the ratio of their standing eye heights within
/// [1 / kBodyScaleRange, kBodyScaleRange]) are mapped 1:1; the torso takes up the difference.
inline constexpr double kBodyScaleRange = 1.25;

class BodyMapping;

/// Per-session state of a mapping: filters, IK seeds, attach state, calibration.
class MappingState {
 public:
  const BodyOutput& last() const { return out_; }
  double person_eye_height() const { return eye_height_; }
  double person_arm_length() const { return arm_length_; }

 private:
  friend class BodyMapping;
  BodyOutput out_;
  bool started_ = false;
  double last_time_ = 0;
  double base_yaw_ = 0;
  double torso_ = 0, torso_target_ = 0;
  RigidTransform X_WS_ = RigidTransform::Identity();  // stage in the world (moved by locomotion)
  bool snap_ready_ = true;
  double eye_height_ = 0, arm_length_ = 0;
  struct Arm {
    std::unique_ptr<kinematics::IkData> ik;
    std::vector<double> q;
    double extension = 0;
    bool attached = true;
    int bad_frames = 0;
    int detached_frames = 0;     // frames short of the hand (detached, or attached at the nearest pose)
    bool recovering = false;     // moving, at a bounded speed, to a configuration that reaches the hand
    bool reached = true;         // the last tracking solve converged
    bool speed_limited = false;  // this frame the URDF speeds held the arm short of that solve
    bool resetting = false;      // moving back to rest because the person asked (not judged meanwhile)
    int hand = 1;                // the person's hand that drives it
    bool taken = false;          // the hand took it with A, still held (no push out until released)
    std::vector<double> recover_q;
    std::vector<double> q_before;  // the previous frame's (speed limits)
  };
  std::vector<Arm> arms_;
  std::vector<bool> at_limit_;
  bool a_before_[2] = {false, false};  // each hand's A (or X) in the previous frame
  std::vector<double> q_before_;  // the previous frame's configuration (speed limits)
  std::unique_ptr<kinematics::KinematicsData> fk_;
};

/// The mapping for one robot and profile. Immutable; Step() is deterministic (the same input
/// stream gives the same output stream) and allocates nothing per frame.
class BodyMapping {
 public:
  /// Errors: profile/robot mismatch (a chain that cannot be built, a rest posture for the wrong
  /// joints), an unknown IK solver.
  static Result<std::shared_ptr<const BodyMapping>> Create(std::shared_ptr<const model::RobotModel> robot,
                                                           RobotProfile profile, MappingOptions options = {});

  const model::RobotModel& robot() const { return *robot_; }
  const RobotProfile& profile() const { return profile_; }
  const MappingOptions& options() const { return options_; }
  /// Where the person's head is over the robot's base (base frame, x and y): the head's pan
  /// axis, or the eye link for a robot without a pan joint. The base follows the head so that
  /// the head stays there (BaseMode::kFollowHeadset): the base's x, y = head - R(yaw) * this.
  const Eigen::Vector2d& head_axis_B() const { return pan_axis_B_; }
  const kinematics::KinematicChain& chain(int arm) const { return *chains_[arm]; }
  /// Per robot link: 1 for the robot's body, what no arm moves but by its first joint (the
  /// base, the torso, the head, the shoulders), whose place follows the base and the torso.
  std::vector<std::uint8_t> BodyLinks() const;

  /// A fresh state: the robot at its rest posture, base at options.X_WS.
  MappingState MakeState() const;

  /// Maps one frame of input; the result is in state.last(). `interest`: where there is
  /// something the person may reach for this frame (objects not held, handles; world frame):
  /// near one the arm must truly be on the hand (ReachModel).
  /// Every joint moves at most its URDF velocity limit times the frame's time (after the first
  /// frame, which places the robot), so a recorded session is one the real robot can perform.
  /// @throws std::invalid_argument if the input has non-finite numbers (validate network input first).
  void Step(MappingState& state, const OperatorInput& input, std::span<const Eigen::Vector3d> interest = {}) const;

  /// Height of the eye link above the floor at torso 0 and head level (m).
  double eye_height_at_torso_zero() const { return eye_height0_; }
  /// Height of the eye link above the floor with the torso all the way up, head level (m).
  double standing_eye_height() const { return standing_eye_; }

 private:
  BodyMapping() = default;
  // Step()'s stages, in order (mapping.cc); StepFrame (mapping_internal.h) is what they share
  // of one frame. The reach model (reach.cc): Judge .. LimitArmSpeed.
  struct StepFrame;
  void Locomote(MappingState& s, const OperatorInput& in, StepFrame& f) const;
  void MapBase(MappingState& s, const StepFrame& f) const;
  void MapTorso(MappingState& s, const StepFrame& f) const;
  void MapHead(MappingState& s, const StepFrame& f) const;
  void Calibrate(MappingState& s, const OperatorInput& in, const StepFrame& f) const;
  void ChooseHand(MappingState& s, const OperatorInput& in) const;
  void MapArm(MappingState& s, const OperatorInput& in, const StepFrame& f, int arm) const;
  // Where the hand puts the arm's tool (ArmOutput::X_WC_target: the stage in the world, the
  // scaled reach, the reach extension), and whether it is near something to grasp or at rest.
  void AimArm(MappingState& s, const ControllerInput& hand, const StepFrame& f, int arm) const;
  void Judge(MappingState& s, const StepFrame& f, int arm, const RigidTransform& goal) const;
  DetachReason WhyDetached(MappingState& s, const StepFrame& f, int arm, const RigidTransform& goal) const;
  // Looks for a configuration that reaches the hand; moves there (recovering) if one is found
  // and the way there is clear.
  bool StartRefold(MappingState& s, const StepFrame& f, int arm, const RigidTransform& goal) const;
  bool RefoldIsClear(const MappingState& s, const StepFrame& f, int arm, std::span<const double> to) const;
  kinematics::IkResult Track(MappingState& s, const StepFrame& f, int arm, const RigidTransform& goal) const;
  kinematics::IkResult Recover(MappingState::Arm& arm, const kinematics::KinematicChain& chain, const RigidTransform& goal,
                               double dt) const;
  Eigen::Vector3d Shoulder(const MappingState& s, int arm) const;  // the arm's first moving joint, world frame
  bool BeyondReach(const MappingState& s, int arm) const;  // the hand's target further than the stretched arm
  // The tracking solve reaches the hand, and only the URDF speeds keep the arm from it.
  static bool FallsBehind(const MappingState::Arm& arm) { return !arm.recovering && arm.reached && arm.speed_limited; }
  // Bounds this frame's motion of the arm by its joints' speeds (keep_path: all joints in
  // proportion); false if it was within them.
  bool LimitArmSpeed(MappingState::Arm& arm, const kinematics::KinematicChain& chain, double dt, bool keep_path) const;
  void LimitSpeeds(MappingState& s, const StepFrame& f) const;
  void ReportLimits(MappingState& s, const StepFrame& f) const;

  std::shared_ptr<const model::RobotModel> robot_;
  RobotProfile profile_;
  MappingOptions options_;
  std::vector<std::shared_ptr<const kinematics::KinematicChain>> chains_;
  std::vector<std::unique_ptr<kinematics::IkSolver>> solvers_;
  // Per arm: tracking, the first frame, a detached arm, the search for a way back.
  std::vector<kinematics::IkOptions> ik_track_, ik_start_, ik_reach_, ik_recover_;
  std::vector<double> rest_q_;          // model configuration at rest
  Eigen::Vector2d pan_axis_B_ = Eigen::Vector2d::Zero();  // head pan axis, base frame (xy)
  double eye_height0_ = 0, standing_eye_ = 0;
  double pan_sign_ = 1, tilt_sign_ = 1;  // +1 when a positive joint angle turns the eye left / down
  std::vector<bool> gripper_dof_;    // per model DOF: driven by a trigger (no limit events)
  std::vector<int> shoulder_joint_;  // per arm: the first moving joint of the chain
  std::vector<double> arm_reach_;    // per arm: shoulder to tool centre, fully stretched (m)
  std::vector<double> max_speed_;    // per model DOF: the URDF velocity limit (infinity: none given)
};

}  // namespace deimos::embody
