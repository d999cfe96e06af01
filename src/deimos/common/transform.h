#pragma once
/// @file
/// Rigid transforms. `RigidTransform` is an Eigen isometry; `X_AB` is the pose of frame B in A,
/// so `p_A = X_AB * p_B` and `X_AC = X_AB * X_BC`. Metres and radians.

#include <Eigen/Geometry>

namespace deimos {

using RigidTransform = Eigen::Isometry3d;

/// URDF convention: fixed-axis roll (x), pitch (y), yaw (z): R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d RotationFromRpy(double roll, double pitch, double yaw);

/// Roll, pitch, yaw of `R` in the URDF convention (pitch in [-pi/2, pi/2]).
Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R);

/// A transform from a translation and a quaternion (x, y, z, w order; normalised here).
RigidTransform MakeTransform(const Eigen::Vector3d& p, double qx, double qy, double qz, double qw);

/// A transform from a translation and URDF roll/pitch/yaw.
RigidTransform MakeTransformRpy(const Eigen::Vector3d& p, const Eigen::Vector3d& rpy);

/// The unit quaternion of a transform's rotation as (x, y, z, w), with w >= 0.
Eigen::Vector4d QuaternionXyzw(const RigidTransform& X);

/// Heading of X about z: the angle of its x axis in the xy plane (rad).
double YawOf(const RigidTransform& X);

/// A frame at `p` turned by `yaw` about z: a base pose, a surface's frame.
RigidTransform YawFrame(const Eigen::Vector3d& p, double yaw);

/// Largest absolute difference between the entries of two 3x4 [R|p] matrices; used to compare
/// poses computed two ways.
double MaxAbsDifference(const RigidTransform& a, const RigidTransform& b);

}  // namespace deimos
