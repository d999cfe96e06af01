#include "deimos/kinematics/forward_kinematics.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace deimos::kinematics {

using model::Joint;
using model::JointType;

KinematicsData::KinematicsData(const model::RobotModel& model)
    : model_(&model),
      X_WL_(model.num_links(), RigidTransform::Identity()),
      joint_q_(model.num_joints(), 0.0),
      plan_(model.num_joints()) {
  for (int i = 0; i < model.num_joints(); ++i) {
    const Joint& j = model.joint(i);
    plan_[i].identity_rotation = j.X_PJ.linear() == Eigen::Matrix3d::Identity();
    for (int k = 0; k < 3; ++k) {
      if (std::abs(j.axis(k)) == 1.0) {
        plan_[i].axis_index = k;
        plan_[i].axis_sign = j.axis(k);
      }
    }
  }
}

namespace {

// R <- R * Rot(e_k, angle): only the two columns orthogonal to e_k change.
void RotateColumns(Eigen::Matrix3d& R, int k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  const int a = (k + 1) % 3, b = (k + 2) % 3;  // Rot(e_k): e_a -> c e_a + s e_b, e_b -> -s e_a + c e_b
  const Eigen::Vector3d col_a = R.col(a);
  R.col(a) = c * col_a + s * R.col(b);
  R.col(b) = c * R.col(b) - s * col_a;
}

}  // namespace

RigidTransform JointMotion(const Joint& joint, const double* q) {
  RigidTransform X = RigidTransform::Identity();
  switch (joint.type) {
    case JointType::kFixed:
      break;
    case JointType::kRevolute:
    case JointType::kContinuous:
      X.linear() = Eigen::AngleAxisd(q[0], joint.axis).toRotationMatrix();
      break;
    case JointType::kPrismatic:
      X.translation() = joint.axis * q[0];
      break;
    case JointType::kPlanar: {
      // In-plane basis (u, v) perpendicular to the axis, then rotation about the axis.
      const Eigen::Vector3d u = joint.axis.unitOrthogonal();
      const Eigen::Vector3d v = joint.axis.cross(u);
      X.translation() = q[0] * u + q[1] * v;
      X.linear() = Eigen::AngleAxisd(q[2], joint.axis).toRotationMatrix();
      break;
    }
    case JointType::kFloating:
      X.translation() = Eigen::Vector3d(q[0], q[1], q[2]);
      X.linear() = RotationFromRpy(q[3], q[4], q[5]);
      break;
  }
  return X;
}

void ForwardKinematics(const model::RobotModel& model, KinematicsData& data, std::span<const double> q,
                       const RigidTransform& X_WR) {
  if (static_cast<int>(q.size()) != model.num_dofs()) {
    throw std::invalid_argument("ForwardKinematics(): q has size " + std::to_string(q.size()) + ", expected " +
                                std::to_string(model.num_dofs()) + " (the DOFs of '" + model.name() + "')");
  }
  if (data.model_ != &model) {
    throw std::invalid_argument("ForwardKinematics(): data was made from another model than '" + model.name() + "'");
  }
  const std::span<const Joint> joints = model.joints();
  data.X_WL_[0] = X_WR;
  // Joints are in depth-first order and joint i's child is link i + 1, so parents come first.
  for (size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    const KinematicsData::JointPlan& plan = data.plan_[i];
    const RigidTransform& X_WP = data.X_WL_[j.parent_link];
    RigidTransform& X_WC = data.X_WL_[j.child_link];
    Eigen::Matrix3d R = plan.identity_rotation ? X_WP.linear() : Eigen::Matrix3d(X_WP.linear() * j.X_PJ.linear());
    Eigen::Vector3d p = X_WP.translation() + X_WP.linear() * j.X_PJ.translation();
    if (j.type != JointType::kFixed) {
      const double* qj = nullptr;
      double value = 0;
      if (j.mimic) {
        value = j.mimic->multiplier * q[joints[j.mimic->leader].q_start] + j.mimic->offset;
        qj = &value;
      } else {
        qj = &q[j.q_start];
        value = *qj;
      }
      if (j.nq == 1 || j.mimic) data.joint_q_[i] = value;
      if ((j.type == JointType::kRevolute || j.type == JointType::kContinuous) && plan.axis_index >= 0) {
        RotateColumns(R, plan.axis_index, plan.axis_sign * value);
      } else if (j.type == JointType::kPrismatic) {
        p += R * (j.axis * value);
      } else {
        const RigidTransform X_JC = JointMotion(j, qj);
        p += R * X_JC.translation();
        R = R * X_JC.linear();
      }
    }
    X_WC.linear() = R;
    X_WC.translation() = p;
  }
}

}  // namespace deimos::kinematics
