#include "deimos/kinematics/kdl_tree.h"

#include <string>

namespace deimos::kinematics {

using model::JointType;

KDL::Frame ToKdl(const RigidTransform& X) {
  const Eigen::Matrix3d& R = X.linear();
  const Eigen::Vector3d& p = X.translation();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(p.x(), p.y(), p.z()));
}

RigidTransform FromKdl(const KDL::Frame& F) {
  RigidTransform X = RigidTransform::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = F.M(r, c);
    X.translation()(r) = F.p(r);
  }
  return X;
}

Result<KDL::Tree> ToKdlTree(const model::RobotModel& model) {
  KDL::Tree tree(model.link(0).name);
  for (const model::Joint& j : model.joints()) {
    const KDL::Frame F_PJ = ToKdl(j.X_PJ);
    const KDL::Vector axis = F_PJ.M * KDL::Vector(j.axis.x(), j.axis.y(), j.axis.z());
    KDL::Joint joint;
    switch (j.type) {
      case JointType::kFixed:
        joint = KDL::Joint(j.name, KDL::Joint::None);
        break;
      case JointType::kRevolute:
      case JointType::kContinuous:
        joint = KDL::Joint(j.name, F_PJ.p, axis, KDL::Joint::RotAxis);
        break;
      case JointType::kPrismatic:
        joint = KDL::Joint(j.name, F_PJ.p, axis, KDL::Joint::TransAxis);
        break;
      default:
        return Error{ErrorCode::kUnsupported, "joint '" + j.name + "' is " + std::string(model::ToString(j.type)) +
                                                  ", which KDL cannot represent"};
    }
    const model::Link& child = model.link(j.child_link);
    KDL::RigidBodyInertia inertia = KDL::RigidBodyInertia::Zero();
    if (child.inertial && child.inertial->mass > 0) {
      const Eigen::Matrix3d& I = child.inertial->I_CC;
      inertia = ToKdl(child.inertial->X_LC) *
                KDL::RigidBodyInertia(child.inertial->mass, KDL::Vector::Zero(),
                                      KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
    }
    if (!tree.addSegment(KDL::Segment(child.name, joint, F_PJ, inertia), model.link(j.parent_link).name)) {
      return InvalidInput("KDL refused segment '" + child.name + "'");
    }
  }
  return tree;
}

}  // namespace deimos::kinematics
