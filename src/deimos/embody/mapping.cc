#include "deimos/embody/mapping.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "deimos/embody/mapping_internal.h"

namespace deimos::embody {

namespace {

using internal::kDetachPulse;
using internal::kReattachPulse;
using internal::MeasureResidual;

constexpr double kPi = std::numbers::pi;
constexpr double kMaxFrameTime = 0.1;   // s: a longer gap between inputs counts as this (a stall is no leap)
constexpr double kMinCalibratedArm = 0.1;    // m: a shorter calibrated arm is a failed calibration (arms 1:1)
constexpr double kMinEyeHeight = 0.3;        // m: eyes lower are no camera height (the body 1:1)
// Snap turns: the right stick beyond kSnapTurnPress turns once; it must come back within
// kSnapTurnRelease before it can turn again.
constexpr double kSnapTurnPress = 0.7, kSnapTurnRelease = 0.3;
constexpr double kTorsoArrived = 1e-4;  // m: this close to its target the torso is there
constexpr double kAtLimit = 1e-9;       // rad or m: a joint this close to a limit is at it
constexpr double kLimitRelease = 0.02;  // rad or m: how far it must leave the limit to report it again

double Wrap(double a) { return std::remainder(a, 2 * kPi); }

// A pose in the person's stage as the robot's: its position scaled by the body scale about the
// body centre (BodyOutput::body_scale).
RigidTransform Scaled(const RigidTransform& X_S, const BodyOutput& out) {
  const Eigen::Vector3d c(out.body_centre.x(), out.body_centre.y(), 0);
  RigidTransform X = X_S;
  X.translation() = c + out.body_scale * (X_S.translation() - c);
  return X;
}

// Yaw of a frame's x axis about the world z, and how far that axis points down.
void YawPitch(const Eigen::Matrix3d& R, double& yaw, double& pitch_down) {
  const Eigen::Vector3d f = R.col(0);
  yaw = std::atan2(f.y(), f.x());
  pitch_down = -std::asin(std::clamp(f.z() / std::max(1e-12, f.norm()), -1.0, 1.0));
}

RigidTransform Planar(double x, double y, double yaw) { return YawFrame(Eigen::Vector3d(x, y, 0), yaw); }

void RequireFinite(const RigidTransform& X, const char* field) {
  if (!X.matrix().allFinite()) throw std::invalid_argument(std::string("BodyMapping::Step(): ") + field + " is not finite");
}

void RequireFinite(double v, const char* field) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string("BodyMapping::Step(): ") + field + " is not finite");
}

// Smoothing factor of a first-order filter with time constant tau over dt.
double Alpha(double dt, double tau) { return tau <= 0 ? 1.0 : 1.0 - std::exp(-dt / tau); }

}  // namespace

std::string_view ToString(EventType type) {
  switch (type) {
    case EventType::kDetached: return "detached";
    case EventType::kReattached: return "reattached";
    case EventType::kJointAtLimit: return "joint_at_limit";
    case EventType::kCalibrationDone: return "calibration_done";
    case EventType::kArmReset: return "arm_reset";
  }
  return "unknown";
}

std::string_view ToString(DetachReason reason) {
  switch (reason) {
    case DetachReason::kNone: return "none";
    case DetachReason::kBeyondReach: return "beyond_reach";
    case DetachReason::kNearObject: return "near_object";
    case DetachReason::kOffTheArm: return "off_the_arm";
    case DetachReason::kRefolding: return "refolding";
    case DetachReason::kTooFast: return "too_fast";
  }
  return "unknown";
}

Result<std::shared_ptr<const BodyMapping>> BodyMapping::Create(std::shared_ptr<const model::RobotModel> robot,
                                                               RobotProfile profile, MappingOptions options) {
  auto m = std::shared_ptr<BodyMapping>(new BodyMapping());
  m->robot_ = robot;
  m->options_ = options;
  m->rest_q_ = robot->ZeroConfiguration();
  const std::string file = profile.source.string();
  for (size_t a = 0; a < profile.arms.size(); ++a) {
    ArmProfile& arm = profile.arms[a];
    auto chain = kinematics::KinematicChain::Create(robot, arm.root, arm.tip);
    if (!chain.ok()) return InvalidInput(file + ": arms[" + std::to_string(a) + "]: " + chain.error().message);
    auto solver = kinematics::MakeIkSolver(options.ik_solver, *chain);
    if (!solver.ok()) return solver.error();
    for (const auto& [name, value] : arm.rest_by_joint) m->rest_q_[*robot->FindDof(name)] = value;
    m->chains_.push_back(*chain);
    m->solvers_.push_back(std::move(solver).value());
  }
  for (size_t a = 0; a < profile.arms.size(); ++a) {
    ArmProfile& arm = profile.arms[a];
    arm.rest.assign(m->chains_[a]->num_dofs(), 0.0);
    m->chains_[a]->FromModel(m->rest_q_, arm.rest);
    kinematics::IkOptions track;
    track.teleoperation = true;
    track.rest_posture = arm.rest;  // a natural elbow in the null space
    track.time_budget = 1.0;        // bounded by attempts, so the mapping is deterministic
    // The prediction, the seed and two starts near it: a detached arm reaches towards the hand
    // and never jumps to a far-away configuration (which a person would feel).
    track.max_attempts = 4;
    kinematics::IkOptions start = track;
    start.teleoperation = false;
    start.max_attempts = 50;
    kinematics::IkOptions reach = track;
    reach.max_attempts = 1;
    // Recovery: the configuration reaching the hand nearest the arm's (the shortest refold;
    // from rest, the search found refolds that left the arm stuck further from the hand).
    kinematics::IkOptions recover = track;
    recover.max_attempts = 12;
    m->ik_track_.push_back(track);
    m->ik_start_.push_back(start);
    m->ik_reach_.push_back(reach);
    m->ik_recover_.push_back(recover);
  }

  // Geometry of the body at rest, in the base frame.
  kinematics::KinematicsData fk(*robot);
  kinematics::ForwardKinematics(*robot, fk, m->rest_q_);
  m->eye_height0_ = fk.X_WL(profile.eye_link).translation().z();
  m->standing_eye_ = m->eye_height0_;
  if (profile.torso_dof >= 0) {
    const model::Dof& torso = robot->dofs()[profile.torso_dof];
    if (torso.bounded) m->standing_eye_ += torso.upper - m->rest_q_[profile.torso_dof];
  }
  if (profile.head_pan_dof >= 0) {
    const model::Joint& pan = robot->joint(robot->dofs()[profile.head_pan_dof].joint);
    m->pan_axis_B_ = (fk.X_WL(pan.parent_link) * pan.X_PJ).translation().head<2>();
  } else {
    m->pan_axis_B_ = fk.X_WL(profile.eye_link).translation().head<2>();
  }
  // Which way the head joints turn the eye: robots differ in their axes' signs.
  auto eye_turn = [&](int dof, bool pitch) {
    if (dof < 0) return 1.0;
    std::vector<double> q = m->rest_q_;
    q[dof] += 0.01;
    kinematics::KinematicsData moved(*robot);
    kinematics::ForwardKinematics(*robot, moved, q);
    double yaw0, pitch0, yaw1, pitch1;
    YawPitch(fk.X_WL(profile.eye_link).linear(), yaw0, pitch0);
    YawPitch(moved.X_WL(profile.eye_link).linear(), yaw1, pitch1);
    return (pitch ? pitch1 - pitch0 : Wrap(yaw1 - yaw0)) >= 0 ? 1.0 : -1.0;
  };
  m->pan_sign_ = eye_turn(profile.head_pan_dof, false);
  m->tilt_sign_ = eye_turn(profile.head_tilt_dof, true);
  for (size_t a = 0; a < profile.arms.size(); ++a) {
    const kinematics::KinematicChain& c = *m->chains_[a];
    // The shoulder is the first moving joint; the reach runs from it through every later
    // joint origin to the tool centre.
    int shoulder = -1;
    double reach = 0;
    for (int j : c.model_joints()) {
      const model::Joint& joint = robot->joint(j);
      if (shoulder >= 0) reach += joint.X_PJ.translation().norm();
      if (shoulder < 0 && joint.type != model::JointType::kFixed) shoulder = j;
    }
    m->shoulder_joint_.push_back(shoulder);
    m->arm_reach_.push_back(reach + profile.arms[a].X_TC.translation().norm());
  }
  m->max_speed_.assign(robot->num_dofs(), std::numeric_limits<double>::infinity());
  for (int i = 0; i < robot->num_dofs(); ++i) {
    const double v = robot->joint(robot->dofs()[i].joint).limits.velocity;
    if (v > 0) m->max_speed_[i] = v;  // 0: the URDF gives none
  }
  m->gripper_dof_.assign(robot->num_dofs(), false);  // grippers reach their limits by design
  for (const ArmProfile& arm : profile.arms) {
    for (int dof : arm.gripper.dofs) m->gripper_dof_[dof] = true;
  }
  m->profile_ = std::move(profile);
  return std::shared_ptr<const BodyMapping>(std::move(m));
}

std::vector<std::uint8_t> BodyMapping::BodyLinks() const {
  const model::RobotModel& robot = *robot_;
  // The joints that move an arm's links against the body: every moving joint of a chain but
  // its first.
  std::vector<std::uint8_t> arm_joint(robot.num_joints(), 0);
  for (const auto& chain : chains_) {
    bool first = true;
    for (int m : chain->model_joints()) {
      if (robot.joint(m).type == model::JointType::kFixed) continue;
      if (!first) arm_joint[m] = 1;
      first = false;
    }
  }
  // A link is the body's when no such joint lies between it and the root (a gripper's finger
  // is below its arm's wrist: it is the arm's).
  std::vector<std::uint8_t> out(robot.num_links(), 1);
  for (int l0 = 0; l0 < robot.num_links(); ++l0) {
    for (int l = l0; l > 0; l = robot.link(l).parent_link) {
      if (arm_joint[robot.link(l).parent_joint]) {
        out[l0] = 0;
        break;
      }
    }
  }
  return out;
}

MappingState BodyMapping::MakeState() const {
  MappingState s;
  s.X_WS_ = options_.X_WS;
  s.out_.q = rest_q_;
  s.out_.arms.resize(profile_.arms.size());
  s.out_.events.reserve(64);
  s.out_.haptics.reserve(8);
  s.at_limit_.assign(robot_->num_dofs(), false);
  s.q_before_ = rest_q_;
  s.fk_ = std::make_unique<kinematics::KinematicsData>(*robot_);
  if (profile_.torso_dof >= 0) s.torso_ = s.torso_target_ = rest_q_[profile_.torso_dof];
  for (size_t a = 0; a < profile_.arms.size(); ++a) {
    MappingState::Arm arm;
    arm.ik = solvers_[a]->MakeData();
    arm.q = profile_.arms[a].rest;
    arm.recover_q = arm.q;
    arm.q_before = arm.q;
    arm.hand = profile_.arms[a].hand;
    s.out_.arms[a].hand = arm.hand;
    s.arms_.push_back(std::move(arm));
  }
  return s;
}

void BodyMapping::Step(MappingState& s, const OperatorInput& in, std::span<const Eigen::Vector3d> interest) const {
  RequireFinite(in.time, "time");
  RequireFinite(in.X_SH, "headset pose");
  for (const ControllerInput& h : in.hands) {
    RequireFinite(h.X_SG, "controller pose");
    RequireFinite(h.trigger, "trigger");
    RequireFinite(h.grip, "grip");
    RequireFinite(h.thumbstick.x(), "thumbstick");
    RequireFinite(h.thumbstick.y(), "thumbstick");
  }
  BodyOutput& out = s.out_;
  out.events.clear();
  out.haptics.clear();
  StepFrame f;
  f.time = in.time;
  f.dt = s.started_ ? std::clamp(in.time - s.last_time_, 0.0, kMaxFrameTime) : 0.0;
  f.first = !s.started_;
  f.interest = interest;
  s.started_ = true;
  s.last_time_ = in.time;
  out.time = in.time;

  Locomote(s, in, f);    // where the person is (and where the thumbsticks walked them)
  MapBase(s, f);         // the base under the person, turning after the head
  MapTorso(s, f);        // the robot's eyes at the person's eyes
  MapHead(s, f);         // the head turned as the headset
  Calibrate(s, in, f);   // the person's eye height and arm length, when asked
  kinematics::ForwardKinematics(*robot_, *s.fk_, out.q, out.X_WB);  // the arms' roots, once
  ChooseHand(s, in);     // one arm: which hand drives it
  for (size_t a = 0; a < profile_.arms.size(); ++a) MapArm(s, in, f, static_cast<int>(a));
  LimitSpeeds(s, f);     // no joint faster than the URDF allows (grippers, head)
  ReportLimits(s, f);    // every joint within its limits; limits reached become events
  s.q_before_ = out.q;
}

void BodyMapping::Locomote(MappingState& s, const OperatorInput& in, StepFrame& f) const {
  YawPitch((s.X_WS_ * in.X_SH).linear(), f.head_yaw, f.head_pitch);
  if (options_.base == BaseMode::kLocomotion) {
    const ComfortSettings& comfort = profile_.comfort;
    // Left stick walks (in the direction the person looks), right stick snap-turns about the head.
    const Eigen::Vector2d stick = in.hands[0].connected ? in.hands[0].thumbstick : Eigen::Vector2d::Zero();
    const Eigen::Rotation2Dd R(f.head_yaw);
    const Eigen::Vector2d step = R * Eigen::Vector2d(stick.y(), -stick.x()) * comfort.walk_speed * f.dt;
    s.X_WS_.translation().head<2>() += step;
    const double turn = in.hands[1].connected ? in.hands[1].thumbstick.x() : 0.0;
    if (std::abs(turn) > kSnapTurnPress && s.snap_ready_) {
      const double angle = turn > 0 ? -comfort.snap_turn : comfort.snap_turn;
      const Eigen::Vector3d p_WH = (s.X_WS_ * Scaled(in.X_SH, s.out_)).translation();
      RigidTransform turn_about_head = RigidTransform::Identity();
      turn_about_head.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      turn_about_head.translation() = p_WH - turn_about_head.linear() * p_WH;
      s.X_WS_ = turn_about_head * s.X_WS_;
      s.base_yaw_ = Wrap(s.base_yaw_ + angle);
      s.snap_ready_ = false;
    } else if (std::abs(turn) < kSnapTurnRelease) {
      s.snap_ready_ = true;
    }
    YawPitch((s.X_WS_ * in.X_SH).linear(), f.head_yaw, f.head_pitch);
  }
  f.k = s.out_.body_scale;
  f.X_WH = s.X_WS_ * Scaled(in.X_SH, s.out_);
}

void BodyMapping::MapBase(MappingState& s, const StepFrame& f) const {
  // A fixed base stays where the first frame put it (under the person then); the person walks on.
  if (profile_.fixed_base && !f.first) return;
  double pan_lo = -kPi, pan_hi = kPi;
  if (profile_.head_pan_dof >= 0) {
    const model::Dof& d = robot_->dofs()[profile_.head_pan_dof];
    if (d.bounded) pan_lo = d.lower, pan_hi = d.upper;
  }
  if (f.first) {
    s.base_yaw_ = f.head_yaw;
  } else {
    s.base_yaw_ = Wrap(s.base_yaw_ + Alpha(f.dt, profile_.comfort.base_yaw_time_constant) * Wrap(f.head_yaw - s.base_yaw_));
  }
  // The head cannot turn further than its limits: then the body turns with it.
  const double rel = Wrap(f.head_yaw - s.base_yaw_);
  if (rel > pan_hi) s.base_yaw_ = Wrap(f.head_yaw - pan_hi);
  if (rel < pan_lo) s.base_yaw_ = Wrap(f.head_yaw - pan_lo);
  const Eigen::Vector2d p_H = f.X_WH.translation().head<2>();
  const Eigen::Vector2d p_B = p_H - Eigen::Rotation2Dd(s.base_yaw_) * pan_axis_B_;
  s.out_.X_WB = Planar(p_B.x(), p_B.y(), s.base_yaw_);
}

void BodyMapping::MapTorso(MappingState& s, const StepFrame& f) const {
  if (profile_.torso_dof < 0 || !options_.follow_torso) return;
  const ComfortSettings& comfort = profile_.comfort;
  const model::Dof& d = robot_->dofs()[profile_.torso_dof];
  const double rest = rest_q_[profile_.torso_dof];
  const double unclamped = rest + (f.X_WH.translation().z() - eye_height0_);
  const double desired = std::clamp(unclamped, d.lower, d.upper);
  // Deadband as backlash: the target follows only by what leaves the band, so a trembling
  // head never moves the torso; at a limit it goes all the way.
  if (f.first || desired != unclamped) {
    s.torso_target_ = desired;
  } else {
    s.torso_target_ = std::clamp(s.torso_target_, desired - comfort.torso_deadband, desired + comfort.torso_deadband);
  }
  if (f.first) {
    s.torso_ = s.torso_target_;
  } else {
    double step = Alpha(f.dt, comfort.torso_time_constant) * (s.torso_target_ - s.torso_);
    const double max_step = std::min(comfort.torso_max_speed, max_speed_[profile_.torso_dof]) * f.dt;
    s.torso_ += std::clamp(step, -max_step, max_step);
    if (std::abs(s.torso_target_ - s.torso_) < kTorsoArrived) s.torso_ = s.torso_target_;  // arrive, not approach
  }
  s.out_.q[profile_.torso_dof] = std::clamp(s.torso_, d.lower, d.upper);
}

void BodyMapping::MapHead(MappingState& s, const StepFrame& f) const {
  if (!options_.follow_head) return;
  std::vector<double>& q = s.out_.q;
  auto set_head = [&](int dof, double target) {
    if (dof < 0) return;
    const model::Dof& d = robot_->dofs()[dof];
    if (d.bounded) target = std::clamp(target, d.lower, d.upper);
    q[dof] = f.first ? target : q[dof] + Alpha(f.dt, profile_.comfort.head_time_constant) * (target - q[dof]);
  };
  set_head(profile_.head_pan_dof, pan_sign_ * Wrap(f.head_yaw - s.base_yaw_));
  set_head(profile_.head_tilt_dof, tilt_sign_ * f.head_pitch);
}

void BodyMapping::Calibrate(MappingState& s, const OperatorInput& in, const StepFrame& f) const {
  if (!in.calibrate) return;  // the person stands upright, arms forward
  // Measured in the person's own (unscaled) stage.
  StepFrame person = f;
  person.k = 1;
  person.X_WH = s.X_WS_ * in.X_SH;
  double length = 0;
  int hands = 0;
  for (int h = 0; h < 2; ++h) {
    if (!in.hands[h].connected) continue;
    length += ((s.X_WS_ * in.hands[h].X_SG).translation() - person.Shoulder(h)).norm();
    ++hands;
  }
  s.eye_height_ = in.X_SH.translation().z();
  if (hands) s.arm_length_ = length / hands;
  // A robot much smaller or larger than the person: the stage scaled to the robot's eyes (from
  // the next frame on; the torso and arms move there at their bounded speeds).
  // (Not for a robot without a camera height: its eyes are its base, and the person looks from
  // their own.)
  const double k = s.eye_height_ > kMinEyeHeight && standing_eye_ > kMinEyeHeight ? standing_eye_ / s.eye_height_ : 1.0;
  const bool far = k > kBodyScaleRange || k < 1 / kBodyScaleRange;
  s.out_.body_scale = options_.scaled_body && far ? k : 1.0;
  s.out_.body_centre = in.X_SH.translation().head<2>();
  s.out_.events.push_back({EventType::kCalibrationDone, in.time, -1, -1, s.eye_height_, s.arm_length_});
}

void BodyMapping::AimArm(MappingState& s, const ControllerInput& hand, const StepFrame& f, int a) const {
  const ComfortSettings& comfort = profile_.comfort;
  MappingState::Arm& arm = s.arms_[a];
  ArmOutput& ao = s.out_.arms[a];
  // Reach extension along the controller's pointing direction (not with the A that just took the arm).
  arm.taken = arm.taken && hand.button_a;
  double push = (hand.button_a && !arm.taken ? 1.0 : 0.0) - (hand.button_b ? 1.0 : 0.0);
  if (options_.base != BaseMode::kLocomotion) push += hand.thumbstick.y();
  arm.extension = std::clamp(arm.extension + push * comfort.reach_speed * f.dt, comfort.reach_extension_min,
                             comfort.reach_extension_max);
  RigidTransform X_WC = s.X_WS_ * Scaled(hand.X_SG, s.out_);
  // At the side: the hand hangs below the shoulder, close to the vertical through it (in the
  // person's own size).
  const Eigen::Vector3d below_shoulder = X_WC.translation() - f.Shoulder(arm.hand);
  const bool at_side = -below_shoulder.z() >= f.k * comfort.rest_drop &&
                       below_shoulder.head<2>().norm() <= f.k * comfort.rest_radius;
  if (options_.scaled_arms && s.arm_length_ > kMinCalibratedArm) {
    const Eigen::Vector3d shoulder_robot = Shoulder(s, a);
    // The horizontal reach scales (the robot's arm is longer or shorter than the person's)
    // beyond a comfortable distance, within which the hand is the robot's 1:1 (resting,
    // carrying); the height stays the hand's, because objects are where they are.
    const Eigen::Vector2d from_shoulder = X_WC.translation().head<2>() - f.Shoulder(arm.hand).head<2>();
    const double d = from_shoulder.norm(), L = f.k * s.arm_length_, R = arm_reach_[a];
    const double d0 = std::min(comfort.scale_from * L, R);
    const double mapped = d <= d0 ? d : d0 + (d - d0) * (R - d0) / std::max(1e-9, L - d0);
    const Eigen::Vector2d p = shoulder_robot.head<2>() + (d > 1e-9 ? Eigen::Vector2d(from_shoulder * (mapped / d)) : Eigen::Vector2d::Zero());
    X_WC.translation().head<2>() = p;
  }
  X_WC.translation() += arm.extension * X_WC.linear().col(0);
  ao.X_WC_target = X_WC;
  ao.reach_extension = arm.extension;
  ao.near_object = std::any_of(f.interest.begin(), f.interest.end(), [&](const Eigen::Vector3d& p) {
    return (p - X_WC.translation()).norm() < comfort.near_object;
  });
  // At rest (the nearest model, nothing to grasp there): reaching for nothing.
  ao.resting = at_side && !ao.near_object && options_.reach == ReachModel::kNearestFeasible;
}

void BodyMapping::MapArm(MappingState& s, const OperatorInput& in, const StepFrame& f, int a) const {
  BodyOutput& out = s.out_;
  std::vector<double>& q = out.q;
  const ArmProfile& ap = profile_.arms[a];
  MappingState::Arm& arm = s.arms_[a];
  ArmOutput& ao = out.arms[a];
  const ControllerInput& hand = in.hands[arm.hand];
  ao.hand = arm.hand;
  const kinematics::KinematicChain& chain = *chains_[a];
  std::copy(arm.q.begin(), arm.q.end(), arm.q_before.begin());
  if (in.reset_arms) {
    // Back to rest at a bounded speed (a reset is no leap), then on to the hand from there.
    arm.recover_q = ap.rest;
    arm.recovering = arm.resetting = true;
    arm.extension = 0;
    if (!arm.attached) out.events.push_back({EventType::kReattached, in.time, a});
    arm.attached = true;
    arm.bad_frames = 0;
    ao.reason = DetachReason::kNone;
    out.events.push_back({EventType::kArmReset, in.time, a});
  }
  // Gripper: the trigger from open (0) to closed (1).
  auto grip = [&] {
    ao.gripper = std::clamp(hand.trigger, 0.0, 1.0);
    for (size_t k = 0; k < ap.gripper.dofs.size(); ++k) {
      q[ap.gripper.dofs[k]] = ap.gripper.At(k, ao.gripper);
    }
  };
  if (!hand.connected || !options_.follow_arms) {  // the arm holds still where it is (or goes on to rest)
    if (arm.resetting) {
      Recover(arm, chain, RigidTransform::Identity(), f.dt);
      arm.resetting = arm.recovering;
    }
    chain.ToModel(arm.q, q);
    if (hand.connected) grip();
    return;
  }
  AimArm(s, hand, f, a);  // where the tool goes
  const RigidTransform X_WR = s.fk_->X_WL(chain.root_link());
  const RigidTransform goal = X_WR.inverse() * ao.X_WC_target * ap.X_TC.inverse();
  kinematics::IkResult r = arm.recovering ? Recover(arm, chain, goal, f.dt) : Track(s, f, a, goal);
  arm.speed_limited = !f.first && LimitArmSpeed(arm, chain, f.dt, ao.near_object);
  if (arm.speed_limited) {
    // What the arm does is where it could get this frame; its residual is measured there.
    MeasureResidual(chain, arm.q, goal, r);
    if (r.status == kinematics::IkStatus::kConverged) r.status = kinematics::IkStatus::kBestEffort;
  }
  chain.ToModel(arm.q, q);
  ao.ik_status = r.status;
  ao.position_error = r.position_error;
  ao.orientation_error = r.orientation_error;
  if (arm.resetting) {
    arm.resetting = arm.recovering;  // not judged on the way back to rest
  } else {
    Judge(s, f, a, goal);
  }
  ao.attached = arm.attached;
  grip();
}

void BodyMapping::ChooseHand(MappingState& s, const OperatorInput& in) const {
  // A robot with one arm: A (or X) pressed on the hand that drives nothing takes the arm; the
  // other hand is then free (the arm follows the new hand at its bounded speed, confirmed by a
  // pulse on it).
  const bool a_now[2] = {in.hands[0].connected && in.hands[0].button_a, in.hands[1].connected && in.hands[1].button_a};
  if (profile_.arms.size() == 1) {
    MappingState::Arm& arm = s.arms_[0];
    const int free = 1 - arm.hand;
    if (a_now[free] && !s.a_before_[free]) {
      arm.hand = free;
      arm.taken = true;
      arm.extension = 0;
      s.out_.haptics.push_back({free, kReattachPulse.intensity, kReattachPulse.duration});
    }
  }
  s.a_before_[0] = a_now[0];
  s.a_before_[1] = a_now[1];
}

void BodyMapping::LimitSpeeds(MappingState& s, const StepFrame& f) const {
  // The arms are limited as they are solved (their residual is measured after); this is for
  // every other joint: grippers, head, anything the profile does not drive.
  if (f.first) return;
  std::vector<double>& q = s.out_.q;
  for (int i = 0; i < robot_->num_dofs(); ++i) {
    const model::Dof& d = robot_->dofs()[i];
    const double max_step = max_speed_[i] * f.dt;
    double diff = q[i] - s.q_before_[i];
    if (!d.bounded && d.type == model::JointType::kContinuous) diff = Wrap(diff);
    if (std::abs(diff) > max_step) q[i] = s.q_before_[i] + std::copysign(max_step, diff);
  }
}

void BodyMapping::ReportLimits(MappingState& s, const StepFrame& f) const {
  // Rising edge only: a joint must leave the limit by kLimitRelease before it can report it
  // again, so one trembling at its limit reports once.
  std::vector<double>& q = s.out_.q;
  for (int i = 0; i < robot_->num_dofs(); ++i) {
    const model::Dof& d = robot_->dofs()[i];
    if (d.bounded) q[i] = std::clamp(q[i], d.lower, d.upper);
    const bool at = d.bounded && (q[i] <= d.lower + kAtLimit || q[i] >= d.upper - kAtLimit);
    if (at && !s.at_limit_[i] && !f.first && !gripper_dof_[i]) {
      s.out_.events.push_back({EventType::kJointAtLimit, f.time, -1, i, q[i] <= d.lower + kAtLimit ? d.lower : d.upper});
    }
    const bool near = d.bounded && (q[i] < d.lower + kLimitRelease || q[i] > d.upper - kLimitRelease);
    s.at_limit_[i] = at || (s.at_limit_[i] && near);
  }
}

}  // namespace deimos::embody
