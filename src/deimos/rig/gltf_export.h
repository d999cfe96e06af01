#pragma once
/// @file
/// A robot (or world) model as a rigged glTF 2.0 binary: one joint node per link, the URDF tree
/// as the node hierarchy, every visual skinned rigidly to its link (or as child mesh nodes),
/// materials and textures embedded, joint metadata in each node's `extras`.

#include <functional>
#include <string>
#include <vector>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/model/robot_model.h"

namespace deimos::rig {

struct GltfExportOptions {
  /// Configuration (model DOF order) of the exported pose; empty: every DOF at zero, clamped.
  std::vector<double> q;
  /// Visuals as child mesh nodes of their link instead of one skinned mesh.
  bool child_meshes = false;
  /// Add an animation "sweep" moving each DOF through its range in turn (2 s per DOF).
  bool sweep = false;
  /// Called after each visual with (done, total); may be empty.
  std::function<void(int, int)> progress;
};

struct GltfExportStats {
  int links = 0;
  int primitives = 0;
  int vertices = 0;
  int textures = 0;
  int missing = 0;  ///< visuals left out (missing or unreadable mesh/texture)
  size_t bytes = 0;
};

/// The glb bytes. Frames: ROS z-up is turned into glTF y-up by the root node's rotation only;
/// every other node is the link frame in its parent link's frame at the exported pose. Skinned
/// vertices are in glTF world coordinates at the exported pose and the inverse bind matrices are
/// the inverse global transforms of the joint nodes there (the skeleton root's rotation
/// included), so the bind pose is the node pose. Each link node's `extras.joint` holds the parent joint: name, type,
/// axis (joint frame), origin (xyz, quat_xyzw in the parent link frame), lower/upper (absent
/// when unbounded), mimic {joint, multiplier, offset}, and the exported position; a node's local
/// transform is origin * motion(position).
/// Unreadable meshes and textures are reported (once each) to `diagnostics` and left out.
/// @throws std::invalid_argument if options.q has the wrong size.
Result<std::string> ExportGlb(const model::RobotModel& model, const GltfExportOptions& options,
                              Diagnostics& diagnostics, GltfExportStats* stats = nullptr);

}  // namespace deimos::rig
