#pragma once
/// @file
/// What the two halves of BodyMapping share (internal to the embody module): the frame that
/// Step()'s stages work from (mapping.cc), and the reach model's pieces that the stages use
/// (reach.cc: tracking, detaching, refolding, the arms' speed limits).

#include <span>

#include "deimos/embody/mapping.h"

namespace deimos::embody {

namespace internal {

// The person's body, estimated from the headset (an adult's proportions; calibration measures
// the arm itself).
constexpr double kShoulderHalfWidth = 0.18;  // m, each shoulder beside the head's centre line
constexpr double kShoulderBelowEyes = 0.25;  // m

// Haptic pulses: detaching is felt strong and long, reattaching light and short.
struct Pulse {
  double intensity, duration;  // 0 .. 1, s
};
constexpr Pulse kDetachPulse{0.8, 0.08}, kReattachPulse{0.3, 0.04};

// The residual of the chain's tip at q against the goal (both in the chain's root frame).
inline void MeasureResidual(const kinematics::KinematicChain& chain, std::span<const double> q,
                            const RigidTransform& goal, kinematics::IkResult& r) {
  RigidTransform X_RT;
  chain.ForwardKinematics(q, X_RT);
  kinematics::PoseError(goal, X_RT, r.position_error, r.orientation_error);
}

}  // namespace internal

// What one Step() works from: the frame's timing and where the person's head is.
struct BodyMapping::StepFrame {
  double time = 0, dt = 0;  // s; dt 0 on the first frame
  bool first = false;
  std::span<const Eigen::Vector3d> interest;  // things to grasp, world frame
  double head_yaw = 0, head_pitch = 0;  // rad, of the headset in the world (pitch: down)
  RigidTransform X_WH = RigidTransform::Identity();  // the headset, in the scaled stage
  double k = 1;  // the scale of the person's stage (MappingOptions::scaled_body)
  // The person's shoulder (0 left, 1 right), estimated from the headset, in the scaled stage.
  Eigen::Vector3d Shoulder(int hand) const {
    const double side = hand == 0 ? internal::kShoulderHalfWidth : -internal::kShoulderHalfWidth;
    const Eigen::Vector2d lateral = k * (Eigen::Rotation2Dd(head_yaw) * Eigen::Vector2d(0, side));
    return Eigen::Vector3d(X_WH.translation().x() + lateral.x(), X_WH.translation().y() + lateral.y(),
                           X_WH.translation().z() - k * internal::kShoulderBelowEyes);
  }
};

}  // namespace deimos::embody
