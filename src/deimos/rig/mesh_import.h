#pragma once
/// @file
/// Mesh files (Collada .dae, .stl, .obj, ...) read through assimp into plain arrays.

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "deimos/common/result.h"

namespace deimos::rig {

/// One triangle mesh of a file, in the file's frame: the file's node hierarchy is applied,
/// including the Collada root node's unit scale. The Collada up-axis is ignored, as ROS tools
/// (rviz, Gazebo) do, so meshes that declare Y_UP but are modelled z-up come out right.
struct ImportedMesh {
  std::vector<Eigen::Vector3f> positions;  ///< m
  std::vector<Eigen::Vector3f> normals;    ///< unit, same size as positions (or empty)
  std::vector<Eigen::Vector2f> uvs;        ///< texture coordinates, origin bottom-left (or empty)
  std::vector<std::uint32_t> indices;      ///< 3 per triangle
  int material = -1;                       ///< index into ImportedScene::materials
};

struct ImportedMaterial {
  Eigen::Vector4f base_color = Eigen::Vector4f(0.8f, 0.8f, 0.8f, 1.0f);  ///< linear RGBA
  std::filesystem::path texture;  ///< diffuse texture file (resolved, existing), or empty
  std::string texture_reference;  ///< as written in the mesh file (for messages), or empty
};

struct ImportedScene {
  std::vector<ImportedMesh> meshes;
  std::vector<ImportedMaterial> materials;
  /// The file carries its own materials (Collada, OBJ with .mtl); false for STL.
  bool has_materials = false;
  /// Total number of vertices over all meshes.
  size_t vertex_count() const;
};

/// Reads `path` with assimp (triangulated). Errors name the file and assimp's reason.
Result<ImportedScene> ImportMeshFile(const std::filesystem::path& path);

/// Every distinct vertex of a mesh file (all its meshes, in the file's frame, as ImportMeshFile
/// reads them): what a convex hull needs. Errors as ImportMeshFile's, and a file without vertices.
Result<std::vector<Eigen::Vector3f>> ImportMeshVertices(const std::filesystem::path& path);

}  // namespace deimos::rig
