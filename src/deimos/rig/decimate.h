#pragma once
/// @file
/// Fewer triangles for visual meshes (meshoptimizer's edge collapses), and Wavefront OBJ files
/// to keep them in: what `deimos simplify --decimate` gives a robot instead of its full meshes.

#include <filesystem>
#include <map>
#include <string>

#include "deimos/common/result.h"
#include "deimos/rig/mesh_import.h"

namespace deimos::rig {

/// What DecimateMesh() did.
struct DecimateResult {
  ImportedMesh mesh;
  size_t triangles_before = 0, triangles_after = 0;
  double error = 0;  ///< the deformation meshoptimizer reports, relative to the mesh's extent
};

/// `mesh` with at most `keep` of its triangles (0 < keep <= 1; never fewer than 12), as long as
/// the surface moves by less than `max_error` of the mesh's extent; where that bound stops it, it
/// keeps more. Vertices that differ in texture coordinate stay apart, so UV seams and open
/// borders stay where they are (meshoptimizer moves no border); a mesh without texture
/// coordinates is first welded by position, and comes out without normals (a reader makes
/// smooth ones). The vertex arrays come out
/// compacted: only vertices the triangles use, in the order they first use them.
/// @throws std::invalid_argument if keep is not in (0, 1] or max_error is negative.
DecimateResult DecimateMesh(const ImportedMesh& mesh, double keep, double max_error = 0.01);

/// The name `source` has in a folder of copies: the one `names` (source -> name) already gives
/// it, else its own stem with `extension`, numbered ("base_2.obj") if another source has that;
/// recorded in `names`.
std::string NameInFolder(const std::filesystem::path& source, const std::string& extension,
                         std::map<std::filesystem::path, std::string>& names);

/// Writes `scene` as `obj` (positions, texture coordinates, normals, one group per mesh) and a
/// material library beside it (`obj` with .mtl): each material's colour, and its texture image
/// copied into the same folder. `textures` maps source texture files to the names already
/// written there, shared across calls (one copy of a texture many meshes use; a name taken by a
/// different file gets a numbered one). Returns the bytes written (textures included).
/// Errors name the file that could not be written.
Result<size_t> WriteObj(const ImportedScene& scene, const std::filesystem::path& obj,
                        std::map<std::filesystem::path, std::string>& textures);

}  // namespace deimos::rig
