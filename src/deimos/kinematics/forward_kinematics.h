#pragma once
/// @file
/// Forward kinematics of a whole RobotModel tree.
///
/// Model/Data split: the model is immutable and shared; a KinematicsData made from it holds
/// the per-configuration results and is reused every call (no allocation per call).

#include <span>
#include <vector>

#include "deimos/common/transform.h"
#include "deimos/model/robot_model.h"

namespace deimos::kinematics {

/// Results of ForwardKinematics() for one model. One per thread/session.
class KinematicsData {
 public:
  /// Sizes everything for `model`; allocates once.
  explicit KinematicsData(const model::RobotModel& model);

  /// World pose of every link (index as in the model), after the last ForwardKinematics().
  std::span<const RigidTransform> X_WL() const { return X_WL_; }
  const RigidTransform& X_WL(int link) const { return X_WL_[link]; }
  /// Position of every one-DOF joint (mimic joints included, with multiplier and offset
  /// applied), 0 for the others; index as in the model's joints.
  std::span<const double> joint_positions() const { return joint_q_; }

 private:
  friend void ForwardKinematics(const model::RobotModel&, KinematicsData&, std::span<const double>,
                                const RigidTransform&);
  // Per joint, precomputed once: is the joint frame's rotation exactly the identity, and is the
  // axis exactly +-x, +-y or +-z (then the motion touches two columns instead of a 3x3 product).
  struct JointPlan {
    bool identity_rotation = false;
    int axis_index = -1;  // 0, 1, 2, or -1 for a general axis
    double axis_sign = 1;
  };
  const model::RobotModel* model_;
  std::vector<RigidTransform> X_WL_;
  std::vector<double> joint_q_;
  std::vector<JointPlan> plan_;
};

/// Computes the world pose of every link for configuration `q` with the root at `X_WR`.
/// @param q  size model.num_dofs(), in model.dofs() order; radians/metres. Not range-checked
///           (limits are the caller's business: FK of any q is well defined).
/// @throws std::invalid_argument if q has the wrong size or `data` was made from another model.
/// Never allocates.
void ForwardKinematics(const model::RobotModel& model, KinematicsData& data, std::span<const double> q,
                       const RigidTransform& X_WR = RigidTransform::Identity());

/// Motion of a joint: the pose of the child link frame in the joint frame, X_JC(q), for the
/// joint's own coordinates `q` (joint.nq entries, or one for a mimic joint).
RigidTransform JointMotion(const model::Joint& joint, const double* q);

}  // namespace deimos::kinematics
