#pragma once
/// @file
/// Collision geometry derived from what a model shows, for descriptions that have none (the
/// IAI kitchen's links carry visuals only). MuJoCo 2.2.2 collides meshes as their convex hulls,
/// which would fill a sink basin or the inside of a cabinet, so each mesh is split into its
/// connected parts and each part becomes its smallest enclosing primitive.

#include <memory>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/model/robot_model.h"

namespace deimos::rig {

struct CollisionOptions {
  /// At most this many primitives per visual mesh: the smallest parts beyond it are merged
  /// into the nearest kept part.
  int max_parts_per_mesh = 24;
  /// Parts whose enclosing box has a diagonal below this are left out (m): screws, seams.
  double min_part_size = 0.01;
  /// The thinnest primitive edge (m): flat parts (a panel modelled as one face) get this thickness.
  double min_thickness = 0.004;
};

struct CollisionStats {
  int links = 0;       ///< links that got collision geometry
  int meshes = 0;      ///< visual meshes decomposed
  int primitives = 0;  ///< collision primitives written
  int parts_merged = 0, parts_dropped = 0;
};

/// A copy of `robot` in which every link that has visuals but no collision gets collision
/// elements: visual primitives as they are; each visual mesh decomposed as above. Links that
/// already have collisions are kept as they are. A mesh that cannot be read is a warning naming
/// the link and file (the link then has no collision).
Result<std::shared_ptr<const model::RobotModel>> DeriveCollisions(const model::RobotModel& robot,
                                                                  const CollisionOptions& options, Diagnostics& diagnostics,
                                                                  CollisionStats* stats = nullptr);

}  // namespace deimos::rig
