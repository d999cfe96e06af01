#include "deimos/kinematics/chain.h"

#include <cmath>

namespace deimos::kinematics {

using model::JointType;

Result<std::shared_ptr<const KinematicChain>> KinematicChain::Create(std::shared_ptr<const model::RobotModel> model,
                                                                     std::string_view root, std::string_view tip) {
  const auto r = model->FindLink(root);
  const auto t = model->FindLink(tip);
  if (!r) return NotFound("robot '" + model->name() + "' has no link '" + std::string(root) + "'");
  if (!t) return NotFound("robot '" + model->name() + "' has no link '" + std::string(tip) + "'");
  const auto path = model->JointPath(*r, *t);
  if (!path) {
    return InvalidInput("link '" + std::string(tip) + "' is not below link '" + std::string(root) + "' in robot '" +
                        model->name() + "', so they do not bound a chain");
  }
  auto chain = std::shared_ptr<KinematicChain>(new KinematicChain());
  chain->root_ = *r;
  chain->tip_ = *t;
  chain->model_joints_ = *path;
  std::vector<int> dof_of_model_dof(model->num_dofs(), -1);
  RigidTransform accumulated = RigidTransform::Identity();
  for (int ji : *path) {
    const model::Joint& j = model->joint(ji);
    if (j.type == JointType::kFixed) {
      accumulated = accumulated * j.X_PJ;
      continue;
    }
    if (j.type == JointType::kPlanar || j.type == JointType::kFloating) {
      return Error{ErrorCode::kUnsupported, "joint '" + j.name + "' on the chain " + std::string(root) + " -> " +
                                                std::string(tip) + " is " + std::string(model::ToString(j.type)) +
                                                "; chains take revolute, continuous and prismatic joints"};
    }
    const model::Joint& leader = j.mimic ? model->joint(j.mimic->leader) : j;
    const int model_dof = leader.q_start;
    if (dof_of_model_dof[model_dof] < 0) {
      if (chain->num_dofs() == kMaxChainDofs) {
        return InvalidInput("the chain " + std::string(root) + " -> " + std::string(tip) + " has more than " +
                            std::to_string(kMaxChainDofs) + " DOFs");
      }
      dof_of_model_dof[model_dof] = chain->num_dofs();
      chain->dofs_.push_back({leader.name, model_dof, leader.type, leader.limits.has_position_limits,
                              leader.limits.lower, leader.limits.upper});
    }
    Segment s;
    s.X_prev_J = accumulated * j.X_PJ;
    s.axis = j.axis;
    s.prismatic = j.type == JointType::kPrismatic;
    s.identity_rotation = s.X_prev_J.linear() == Eigen::Matrix3d::Identity();
    for (int k = 0; k < 3; ++k) {
      if (std::abs(j.axis(k)) == 1.0) {
        s.axis_index = k;
        s.axis_sign = j.axis(k);
      }
    }
    s.dof = dof_of_model_dof[model_dof];
    if (j.mimic) {
      s.multiplier = j.mimic->multiplier;
      s.offset = j.mimic->offset;
    }
    chain->segments_.push_back(s);
    accumulated = RigidTransform::Identity();
  }
  if (chain->segments_.size() > static_cast<size_t>(kMaxChainSegments)) {
    return InvalidInput("the chain " + std::string(root) + " -> " + std::string(tip) + " has more than " +
                        std::to_string(kMaxChainSegments) + " moving joints");
  }
  chain->X_last_T_ = accumulated;
  chain->model_ = std::move(model);
  if (chain->dofs_.empty()) {
    return InvalidInput("the chain " + std::string(root) + " -> " + std::string(tip) + " has no moving joint");
  }
  return std::shared_ptr<const KinematicChain>(std::move(chain));
}

std::string KinematicChain::Describe() const {
  return model_->name() + " " + model_->link(root_).name + " -> " + model_->link(tip_).name;
}

void KinematicChain::ForwardKinematics(std::span<const double> q, RigidTransform& X_RT, ChainJacobian* J,
                                       std::span<Eigen::Vector3d> origins) const {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  // Joint origins and axes in the root frame, for the Jacobian.
  Eigen::Vector3d origin[kMaxChainSegments];
  Eigen::Vector3d axis[kMaxChainSegments];
  const int n = static_cast<int>(segments_.size());
  for (int k = 0; k < n; ++k) {
    const Segment& s = segments_[k];
    p += R * s.X_prev_J.translation();
    if (!s.identity_rotation) R = R * s.X_prev_J.linear();
    const double value = s.multiplier * q[s.dof] + s.offset;
    if (!origins.empty()) origins[k] = p;
    if (J) {
      origin[k] = p;
      axis[k] = s.axis_index >= 0 ? Eigen::Vector3d(s.axis_sign * R.col(s.axis_index)) : Eigen::Vector3d(R * s.axis);
    }
    if (s.prismatic) {
      p += R * (s.axis * value);
    } else if (s.axis_index >= 0) {
      const double angle = s.axis_sign * value;
      const double c = std::cos(angle), sn = std::sin(angle);
      const int a = (s.axis_index + 1) % 3, b = (s.axis_index + 2) % 3;
      const Eigen::Vector3d col_a = R.col(a);
      R.col(a) = c * col_a + sn * R.col(b);
      R.col(b) = c * R.col(b) - sn * col_a;
    } else {
      R = R * Eigen::AngleAxisd(value, s.axis).toRotationMatrix();
    }
  }
  X_RT.linear() = R * X_last_T_.linear();
  X_RT.translation() = p + R * X_last_T_.translation();
  if (!J) return;
  J->setZero(6, num_dofs());
  const Eigen::Vector3d& p_T = X_RT.translation();
  for (int k = 0; k < n; ++k) {
    const Segment& s = segments_[k];
    if (s.prismatic) {
      J->col(s.dof).head<3>() += s.multiplier * axis[k];
    } else {
      J->col(s.dof).head<3>() += s.multiplier * axis[k].cross(p_T - origin[k]);
      J->col(s.dof).tail<3>() += s.multiplier * axis[k];
    }
  }
}

std::vector<double> KinematicChain::MidLimits() const {
  std::vector<double> q(dofs_.size(), 0.0);
  for (size_t i = 0; i < dofs_.size(); ++i) {
    if (dofs_[i].bounded) q[i] = 0.5 * (dofs_[i].lower + dofs_[i].upper);
  }
  return q;
}

void KinematicChain::FromModel(std::span<const double> q_model, std::span<double> q_chain) const {
  for (int i = 0; i < num_dofs(); ++i) q_chain[i] = q_model[dofs_[i].model_dof];
}

void KinematicChain::ToModel(std::span<const double> q_chain, std::span<double> q_model) const {
  for (int i = 0; i < num_dofs(); ++i) q_model[dofs_[i].model_dof] = q_chain[i];
}

}  // namespace deimos::kinematics
