// The reach model: how an arm tracks the hand, when it detaches and why, and how it refolds
// to another configuration that reaches the hand (along a path checked to sweep through
// nothing to grasp), all within the URDF's joint speeds.
#include "deimos/embody/mapping.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "deimos/embody/mapping_internal.h"

namespace deimos::embody {

namespace {

using internal::kDetachPulse;
using internal::kReattachPulse;
using internal::MeasureResidual;

constexpr int kRecoveryPeriod = 30;     // frames between searches while short of the hand (1/3 s at 90 Hz)
constexpr double kRecoverySpeed = 3.0;  // rad/s (m/s) of a recovering arm, where its joints' URDF limits allow
// A refold is a motion the person did not make: on its joint-linear path no part of the arm
// may come within kRefoldClearance of a thing to grasp (but the one at the hand), checked
// every kRefoldStep of the largest joint's travel.
constexpr double kRefoldClearance = 0.1;  // m
constexpr double kRefoldStep = 0.05;      // rad (m)
constexpr double kRefoldDip = 0.02;       // m

double DistanceToSegment(const Eigen::Vector3d& x, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((x - a).dot(ab) / std::max(1e-12, ab.squaredNorm()), 0.0, 1.0);
  return (a + t * ab - x).norm();
}

}  // namespace

void BodyMapping::Judge(MappingState& s, const StepFrame& f, int a, const RigidTransform& goal) const {
  const ComfortSettings& comfort = profile_.comfort;
  BodyOutput& out = s.out_;
  MappingState::Arm& arm = s.arms_[a];
  ArmOutput& ao = out.arms[a];
  const int hand = arm.hand;
  // Near something to grasp (or always, in the strict model) the tool must be on the hand;
  // elsewhere the nearest pose the arm can take will do while it is within follow_*.
  // A hand at rest by the person's side reaches for nothing: attached however far it is.
  const bool strict = options_.reach == ReachModel::kStrict || ao.near_object;
  const bool resting = ao.resting;  // never near something to grasp, never strict
  const double pe = ao.position_error, oe = ao.orientation_error;
  const bool far = strict ? pe > comfort.detach_position || oe > comfort.detach_orientation
                          : !resting && (pe > comfort.follow_position || oe > comfort.follow_orientation);
  const bool close = strict ? pe < comfort.reattach_position && oe < comfort.reattach_orientation
                            : resting || (pe < 0.75 * comfort.follow_position && oe < 0.75 * comfort.follow_orientation);
  if (arm.attached) {
    arm.bad_frames = far ? arm.bad_frames + 1 : 0;
    if (arm.bad_frames >= comfort.detach_frames) {
      arm.attached = false;
      ao.reason = WhyDetached(s, f, a, goal);
      Event e{EventType::kDetached, f.time, a, -1, pe, oe};
      e.reason = ao.reason;
      out.events.push_back(e);
      out.haptics.push_back({hand, kDetachPulse.intensity, kDetachPulse.duration});
    }
  } else if (!arm.recovering) {
    // While detached (and not on the way to another configuration) the reason follows the
    // hand: out beyond the stretched arm, behind it (faster than the joints), or back within it.
    if (BeyondReach(s, a)) {
      ao.reason = DetachReason::kBeyondReach;
    } else if (FallsBehind(arm)) {
      ao.reason = DetachReason::kTooFast;
    } else if (ao.reason == DetachReason::kBeyondReach || ao.reason == DetachReason::kRefolding ||
               ao.reason == DetachReason::kTooFast) {
      ao.reason = ao.near_object ? DetachReason::kNearObject : DetachReason::kOffTheArm;
    }
  }
  if (!arm.attached && close && !arm.recovering) {
    arm.attached = true;
    arm.bad_frames = 0;
    ao.reason = DetachReason::kNone;
    out.events.push_back({EventType::kReattached, f.time, a});
    out.haptics.push_back({hand, kReattachPulse.intensity, kReattachPulse.duration});
  }
}

DetachReason BodyMapping::WhyDetached(MappingState& s, const StepFrame& f, int a, const RigidTransform& goal) const {
  if (BeyondReach(s, a)) return DetachReason::kBeyondReach;
  // The arm reaches the hand where it is going but the hand moves faster than its joints: it
  // follows on at their speed (a refold would go no faster) and takes the hand when it is there.
  if (FallsBehind(s.arms_[a])) return DetachReason::kTooFast;
  // Can another configuration put the tool on the hand? Then the arm refolds there, at a
  // bounded speed (if the way there is clear), and the detach is the refolding's.
  if (StartRefold(s, f, a, goal)) return DetachReason::kRefolding;
  return s.out_.arms[a].near_object ? DetachReason::kNearObject : DetachReason::kOffTheArm;
}

bool BodyMapping::StartRefold(MappingState& s, const StepFrame& f, int a, const RigidTransform& goal) const {
  MappingState::Arm& arm = s.arms_[a];
  const kinematics::IkResult global = solvers_[a]->Solve(*arm.ik, goal, arm.q, ik_recover_[a]);
  if (global.status != kinematics::IkStatus::kConverged || !RefoldIsClear(s, f, a, arm.ik->q())) return false;
  std::copy(arm.ik->q().begin(), arm.ik->q().end(), arm.recover_q.begin());
  arm.recovering = true;
  return true;
}

bool BodyMapping::RefoldIsClear(const MappingState& s, const StepFrame& f, int a, std::span<const double> to) const {
  // The arm as a polyline through its moving joints' origins to the tool centre, at every step
  // of the joint-linear path from where it is to `to`: clear of every point of interest but the
  // ones at the hand (those the person reaches for, where the refold takes the tool). Near
  // something to grasp, which stands on furniture the mapping does not know, the tool centre
  // also may not dip below where it starts and ends (less kRefoldDip): the gripper sweeps
  // through no counter under it.
  const MappingState::Arm& arm = s.arms_[a];
  const kinematics::KinematicChain& chain = *chains_[a];
  const Eigen::Vector3d p_hand = s.out_.arms[a].X_WC_target.translation();
  double lowest = -INFINITY;
  const double near = profile_.comfort.near_object;
  double travel = 0;
  for (size_t i = 0; i < arm.q.size(); ++i) travel = std::max(travel, std::abs(to[i] - arm.q[i]));
  const int steps = std::max(1, static_cast<int>(std::ceil(travel / kRefoldStep)));
  const RigidTransform X_WR = s.fk_->X_WL(chain.root_link());
  const RigidTransform X_TC = profile_.arms[a].X_TC;
  const int n = static_cast<int>(chain.segments().size());
  std::array<double, kinematics::kMaxChainDofs> q{};
  std::array<Eigen::Vector3d, kinematics::kMaxChainSegments + 1> p{};
  for (int k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    for (size_t i = 0; i < arm.q.size(); ++i) q[i] = arm.q[i] + t * (to[i] - arm.q[i]);
    RigidTransform X_RT;
    chain.ForwardKinematics(std::span<const double>(q.data(), arm.q.size()), X_RT, nullptr, std::span(p.data(), n));
    p[n] = (X_RT * X_TC).translation();
    for (int j = 0; j <= n; ++j) p[j] = X_WR * p[j];
    if (k == 0) {  // where it starts
      if (s.out_.arms[a].near_object) lowest = std::min(p[n].z(), p_hand.z()) - kRefoldDip;
      continue;
    }
    if (p[n].z() < lowest) return false;
    for (const Eigen::Vector3d& x : f.interest) {
      if ((x - p_hand).norm() < near) continue;
      for (int j = 0; j < n; ++j) {
        if (DistanceToSegment(x, p[j], p[j + 1]) < kRefoldClearance) return false;
      }
    }
  }
  return true;
}

Eigen::Vector3d BodyMapping::Shoulder(const MappingState& s, int a) const {
  const model::Joint& sj = robot_->joint(shoulder_joint_[a]);
  return (s.fk_->X_WL(sj.parent_link) * sj.X_PJ).translation();
}

bool BodyMapping::BeyondReach(const MappingState& s, int a) const {
  return (s.out_.arms[a].X_WC_target.translation() - Shoulder(s, a)).norm() > arm_reach_[a];
}

bool BodyMapping::LimitArmSpeed(MappingState::Arm& arm, const kinematics::KinematicChain& chain, double dt,
                                bool keep_path) const {
  // How much of this frame's motion each joint can make at its URDF speed. Near something to
  // grasp every joint makes the same share (the arm moves along the straight line in joint
  // space, which for a frame's motion is the tool's straight line: it does not swing into what
  // it has just let go of); elsewhere each joint goes as far as it can (the arm keeps up).
  double share = 1;
  std::array<double, kinematics::kMaxChainDofs> d{};
  for (size_t i = 0; i < arm.q.size(); ++i) {
    const kinematics::ChainDof& dof = chain.dofs()[i];
    const double max_step = max_speed_[dof.model_dof] * dt;
    d[i] = kinematics::DofDifference(dof, arm.q[i], arm.q_before[i]);
    if (std::abs(d[i]) > max_step) share = std::min(share, max_step / std::abs(d[i]));
  }
  if (share >= 1) return false;
  for (size_t i = 0; i < arm.q.size(); ++i) {
    const double max_step = max_speed_[chain.dofs()[i].model_dof] * dt;
    arm.q[i] = arm.q_before[i] + (keep_path ? share * d[i] : std::clamp(d[i], -max_step, max_step));
  }
  return true;
}

kinematics::IkResult BodyMapping::Recover(MappingState::Arm& arm, const kinematics::KinematicChain& chain,
                                          const RigidTransform& goal, double dt) const {
  // On the way back to a configuration that reaches the hand (or to rest): along the straight
  // line in joint space (the path RefoldIsClear checks), as fast as the slowest joint allows.
  kinematics::IkResult r;
  double time_left = 0;  // s, at the bounded speeds
  for (size_t i = 0; i < arm.q.size(); ++i) {
    const double speed = std::min(kRecoverySpeed, max_speed_[chain.dofs()[i].model_dof]);
    time_left = std::max(time_left, std::abs(arm.recover_q[i] - arm.q[i]) / speed);
  }
  if (time_left <= dt) {
    std::copy(arm.recover_q.begin(), arm.recover_q.end(), arm.q.begin());
    arm.recovering = false;
  } else {
    const double t = dt / time_left;
    for (size_t i = 0; i < arm.q.size(); ++i) arm.q[i] += t * (arm.recover_q[i] - arm.q[i]);
  }
  MeasureResidual(chain, arm.q, goal, r);
  r.status = kinematics::IkStatus::kBestEffort;
  return r;
}

kinematics::IkResult BodyMapping::Track(MappingState& s, const StepFrame& f, int a, const RigidTransform& goal) const {
  // The first frame may go anywhere (the arm starts at the hand); then the arm tracks.
  // A detached arm just reaches towards the hand (one start); recovery looks wider.
  // An arm that was already short of the hand (detached, or attached at the nearest pose it
  // can take) just reaches on from where it is: restarts find nothing better out of reach.
  MappingState::Arm& arm = s.arms_[a];
  const kinematics::IkOptions& ik = f.first ? ik_start_[a] : arm.attached && arm.reached ? ik_track_[a] : ik_reach_[a];
  const kinematics::IkResult r = solvers_[a]->Solve(*arm.ik, goal, arm.q, ik);
  arm.reached = r.status == kinematics::IkStatus::kConverged;
  std::copy(arm.ik->q().begin(), arm.ik->q().end(), arm.q.begin());
  // Short of the hand for a while (no solve near the arm's configuration reaches it: detached,
  // or attached at the nearest pose it can take): look for the configuration nearest the arm's
  // that reaches the hand, and go there if the way there sweeps through nothing to grasp. (A
  // detached arm whose solve reaches the hand is only behind it, and catching up.)
  const bool short_of_hand = !arm.reached;
  const bool at_rest = arm.attached && s.out_.arms[a].resting;  // reaching for nothing
  if (short_of_hand && ++arm.detached_frames % kRecoveryPeriod == 0 && !at_rest) StartRefold(s, f, a, goal);
  if (!short_of_hand) arm.detached_frames = 0;
  return r;
}

}  // namespace deimos::embody
