#pragma once
/// @file
/// MJCF (MuJoCo's model format) generated from our models, for MuJoCo 2.2.2.

#include <string>

#include "deimos/common/result.h"
#include "deimos/sim/world.h"

namespace deimos::sim {

struct MjcfOptions {
  double timestep = 1.0 / 720;  ///< s: 8 physics steps per 90 Hz tick
  int max_contacts = 400;       ///< MuJoCo's nconmax (more are dropped, and counted as a warning)
  int max_constraints = 2000;   ///< MuJoCo's njmax
};

/// The world's furniture as a static body tree (its joints as MuJoCo joints with their limits,
/// damping and friction; mimic joints as equality constraints), every object as a free body at
/// its spawn pose. Geometry comes from the `<collision>` elements (boxes, cylinders, spheres;
/// meshes are not handled yet and are reported). Masses and inertias are bounded so MuJoCo
/// accepts them (a minimum mass, the triangle inequality restored). Body names are
/// `<model>/<link>`, joint names `<model>/<joint>`.
/// With `robot`, its root link is a body `robot/<link>` on planar joints `robot/base_x`,
/// `robot/base_y`, `robot/base_yaw`, and every other link a mocap body `robot/<link>` (placed at
/// world.X_WB_start in the zero configuration; the simulation moves them), in the collision
/// class that touches the world but not itself. Collision meshes must be STL or OBJ (absolute paths are written).
Result<std::string> GenerateMjcf(const WorldModel& world, const MjcfOptions& options = {},
                                 const model::RobotModel* robot = nullptr);

}  // namespace deimos::sim
