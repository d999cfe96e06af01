#pragma once
/// @file
/// MJCF (MuJoCo's model format) generated from our models, for MuJoCo 2.2.2.

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/sim/world.h"

namespace deimos::sim {

struct MjcfOptions {
  double timestep = 1.0 / 720;  ///< s: 8 physics steps per 90 Hz tick
  /// MuJoCo's nconmax (more are dropped, and counted as a warning); 0: sized from the world,
  /// 60 + 30 per object (a kitchen with three objects used at most 28).
  int max_contacts = 0;
  /// MuJoCo's njmax (more are dropped, and counted as a warning); 0: sized from the world,
  /// 250 + 100 per object + 2 per furniture joint (a kitchen with three objects used at most 116).
  /// MuJoCo 2.2 keeps njmax x njmax matrices in every mjData, made and zeroed for each session
  /// and each collision checker: the 2000 this was cost the IAI kitchen's trials a fifth of their time.
  int max_constraints = 0;
  /// Reads the vertices of a collision mesh that MuJoCo 2.2 cannot read itself (anything but
  /// STL and OBJ: Collada .dae, ...), in the file's frame. Given, such a mesh goes into the model
  /// as its vertices (MuJoCo collides their convex hull, as it does for the files it reads);
  /// not given, it is an error naming the link and the file. session::Session gives rig's importer.
  std::function<Result<std::vector<Eigen::Vector3f>>(const std::filesystem::path&)> read_mesh;
  /// Robot links whose collision geometry is left out (an envelope for planners, not a body):
  /// such a link is a frame only, as one without geometry.
  std::vector<std::string> envelopes;
};

/// The world's furniture as a static body tree (its joints as MuJoCo joints with their limits,
/// damping and friction; mimic joints as equality constraints), every object as a free body at
/// its spawn pose. Geometry comes from the `<collision>` elements (boxes, cylinders, spheres;
/// meshes are not handled yet and are reported). Masses and inertias are bounded so MuJoCo
/// accepts them (a minimum mass, the triangle inequality restored). Body names are
/// `<model>/<link>`, joint names `<model>/<joint>`.
/// With `robot`, its root link is a body `robot/<link>` on planar joints `robot/base_x`,
/// `robot/base_y`, `robot/base_yaw` (with the geometry of the links fixed to it), and every other
/// link with collision geometry a mocap body `robot/<link>` (placed at world.X_WB_start in the
/// zero configuration; the simulation moves them), in the collision class that touches the world
/// but not itself; links without geometry have no body. Collision meshes: STL and OBJ by path (absolute),
/// others through `options.read_mesh`.
Result<std::string> GenerateMjcf(const WorldModel& world, const MjcfOptions& options = {},
                                 const model::RobotModel* robot = nullptr);

}  // namespace deimos::sim
