#pragma once
/// @file
/// Triangle meshes of URDF primitives (box, cylinder along z, sphere), centred at the origin.

#include "deimos/model/robot_model.h"
#include "deimos/rig/mesh_import.h"

namespace deimos::rig {

/// Flat-shaded box, smooth cylinder sides with flat caps, or a UV sphere; outward normals,
/// counter-clockwise triangles. `segments` around cylinders and spheres. Texture coordinates are
/// in metres along the surface (a box face along its longer side, a cylinder's side unrolled
/// and its caps seen from above, a sphere's longitude and latitude as arc lengths), so a
/// repeating texture has the same real size on every primitive.
/// @throws std::invalid_argument for a mesh geometry.
ImportedMesh Tessellate(const model::Geometry& geometry, int segments = 32);

}  // namespace deimos::rig
