#pragma once
/// @file
/// Internal to sim (MuJoCo's headers stay inside the module): a world-aligned box around a
/// MuJoCo geom as placed in an mjData, and MuJoCo's narrow phase for a pair of geoms, shared by
/// the simulation and the collision checker.

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <utility>

namespace deimos::sim::internal {

/// Generous for round shapes and meshes; grown by `margin` on every side; infinite for a plane.
inline void GeomBox(const mjModel* m, const mjData* d, int g, Eigen::Vector3d& lo, Eigen::Vector3d& hi,
                    double margin = 0.0) {
  const Eigen::Map<const Eigen::Vector3d> p(d->geom_xpos + 3 * g);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(d->geom_xmat + 9 * g);
  const mjtNum* size = m->geom_size + 3 * g;
  Eigen::Vector3d half;
  switch (m->geom_type[g]) {
    case mjGEOM_PLANE:
      lo = Eigen::Vector3d::Constant(-INFINITY);
      hi = Eigen::Vector3d::Constant(INFINITY);
      return;
    case mjGEOM_BOX:
    case mjGEOM_ELLIPSOID: half = R.cwiseAbs() * Eigen::Vector3d(size[0], size[1], size[2]); break;
    case mjGEOM_SPHERE: half = Eigen::Vector3d::Constant(size[0]); break;
    case mjGEOM_CAPSULE: half = R.cwiseAbs() * Eigen::Vector3d(size[0], size[0], size[1] + size[0]); break;
    case mjGEOM_CYLINDER: half = R.cwiseAbs() * Eigen::Vector3d(size[0], size[0], size[1]); break;
    default: half = Eigen::Vector3d::Constant(m->geom_rbound[g]); break;
  }
  lo = p - half - Eigen::Vector3d::Constant(margin);
  hi = p + half + Eigen::Vector3d::Constant(margin);
}

/// MuJoCo's own narrow phase for geoms g1 and g2 as placed in `d`: the contacts closer than
/// `margin` into `buffer` (room for mjMAXCONPAIR), their deepest penetration in `depth`
/// (-INFINITY with none). -1 where MuJoCo has no function for the pair's types.
inline int NarrowPhase(const mjModel* m, mjData* d, int g1, int g2, double margin, mjContact* buffer, double& depth) {
  if (m->geom_type[g1] > m->geom_type[g2]) std::swap(g1, g2);
  depth = -INFINITY;
  mjfCollision collide = mjCOLLISIONFUNC[m->geom_type[g1]][m->geom_type[g2]];
  if (!collide) return -1;
  const int n = collide(m, d, buffer, g1, g2, margin);
  for (int k = 0; k < n; ++k) depth = std::max(depth, -buffer[k].dist);
  return n;
}

}  // namespace deimos::sim::internal
