#pragma once
/// @file
/// `deimos simplify`: a URDF whose meshes are replaced by fitted primitives, everything else
/// (kinematics, limits, mimic, inertials, materials, transmissions, gazebo blocks) kept as is.

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/model/robot_model.h"

namespace deimos::rig {

/// A primitive enclosing a point set: `geometry` (box, cylinder along its z, or sphere) placed
/// at `X_GP` in the points' frame G.
struct FittedPrimitive {
  model::Geometry geometry;
  RigidTransform X_GP = RigidTransform::Identity();
  double volume = 0;  ///< m^3
};

/// The smallest-volume enclosing box, cylinder or sphere, tried in the points' own axes and in
/// their principal axes. Never allocates beyond O(1).
/// @throws std::invalid_argument if `points` is empty.
FittedPrimitive FitPrimitive(std::span<const Eigen::Vector3d> points);

struct SimplifyOptions {
  std::vector<std::filesystem::path> package_path;
  /// Written into the header comment (e.g. the licence of the source description).
  std::string note;
  /// Inertias that are not physically valid (principal moments that break the triangle
  /// inequality) become the nearest valid one: the two smaller moments raised by the same amount
  /// until they add up to the largest, in the same principal axes. Each repair is named in the
  /// header comment. Mass, centre of mass and kinematics are never changed.
  bool repair_inertias = false;
  /// 0: every mesh becomes a primitive. In (0, 1]: collision meshes still do, but visual meshes
  /// stay meshes with at most this share of their triangles (DecimateMesh), written as OBJ (with
  /// its MTL and the textures it uses) into `mesh_dir` and referred to as `mesh_uri` + file name.
  double decimate = 0;
  std::filesystem::path mesh_dir;
  std::string mesh_uri;
};

struct SimplifyStats {
  int meshes_replaced = 0;
  int meshes_missing = 0;
  int textures_removed = 0;
  int boxes = 0, cylinders = 0, spheres = 0;
  int inertias_repaired = 0;
  int visuals_decimated = 0;  ///< visual elements given a decimated mesh
  int meshes_written = 0;     ///< OBJ files written (one per source mesh)
  size_t triangles_before = 0, triangles_after = 0;  ///< over the meshes written
  size_t bytes_written = 0;   ///< OBJ, MTL and texture files
};

/// Reads `input`, validates it as a robot (the same loader as everywhere), replaces each mesh
/// by FitPrimitive() of its (scaled) vertices (or, with `decimate`, each visual mesh by a
/// decimated copy) and drops the URDF's texture references, and returns the new URDF text. A
/// missing mesh is a warning and its visual/collision is left out. Errors: the robot does not
/// load; `decimate` outside [0, 1]; a mesh file that cannot be written (named).
Result<std::string> SimplifyUrdf(const std::filesystem::path& input, const SimplifyOptions& options,
                                 Diagnostics& diagnostics, SimplifyStats* stats = nullptr);

}  // namespace deimos::rig
