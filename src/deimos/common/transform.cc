#include "deimos/common/transform.h"

#include <algorithm>
#include <cmath>

namespace deimos {

Eigen::Matrix3d RotationFromRpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  double roll, yaw;
  if (std::abs(R(2, 0)) < 1.0 - 1e-12) {
    roll = std::atan2(R(2, 1), R(2, 2));
    yaw = std::atan2(R(1, 0), R(0, 0));
  } else {  // gimbal lock: put everything into yaw
    roll = 0.0;
    yaw = std::atan2(-R(0, 1), R(1, 1));
  }
  return {roll, pitch, yaw};
}

RigidTransform MakeTransform(const Eigen::Vector3d& p, double qx, double qy, double qz, double qw) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  X.translation() = p;
  return X;
}

RigidTransform MakeTransformRpy(const Eigen::Vector3d& p, const Eigen::Vector3d& rpy) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = RotationFromRpy(rpy.x(), rpy.y(), rpy.z());
  X.translation() = p;
  return X;
}

Eigen::Vector4d QuaternionXyzw(const RigidTransform& X) {
  Eigen::Quaterniond q(X.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {q.x(), q.y(), q.z(), q.w()};
}

double YawOf(const RigidTransform& X) { return std::atan2(X.linear()(1, 0), X.linear()(0, 0)); }

RigidTransform YawFrame(const Eigen::Vector3d& p, double yaw) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = p;
  return X;
}

double MaxAbsDifference(const RigidTransform& a, const RigidTransform& b) {
  return (a.matrix().topRows<3>() - b.matrix().topRows<3>()).cwiseAbs().maxCoeff();
}

}  // namespace deimos
