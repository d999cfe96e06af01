#pragma once
/// @file
/// Conversion of a RobotModel to Orocos KDL (written here, not with kdl_parser, which drags in
/// ROS and crashes on bad input). Used as the reference in cross-checks and benchmarks.

#include <kdl/tree.hpp>

#include "deimos/common/result.h"
#include "deimos/model/robot_model.h"

namespace deimos::kinematics {

/// The KDL tree of `model`: one segment per link (named as the link), rooted at the model's
/// root link. KDL has no mimic joints: give each mimic joint its computed position
/// (KinematicsData::joint_positions()).
/// @returns kUnsupported for planar and floating joints, which KDL cannot represent.
Result<KDL::Tree> ToKdlTree(const model::RobotModel& model);

/// KDL frame of a rigid transform.
KDL::Frame ToKdl(const RigidTransform& X);
/// Rigid transform of a KDL frame.
RigidTransform FromKdl(const KDL::Frame& F);

}  // namespace deimos::kinematics
