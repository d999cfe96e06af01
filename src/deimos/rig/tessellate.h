#pragma once
/// @file
/// Triangle meshes of URDF primitives (box, cylinder along z, sphere), centred at the origin.

#include "deimos/model/robot_model.h"
#include "deimos/rig/mesh_import.h"

namespace deimos::rig {

/// Flat-shaded box, smooth cylinder sides with flat caps, or a UV sphere; outward normals,
/// counter-clockwise triangles. `segments` around cylinders and spheres.
/// @throws std::invalid_argument for a mesh geometry.
ImportedMesh Tessellate(const model::Geometry& geometry, int segments = 32);

}  // namespace deimos::rig
