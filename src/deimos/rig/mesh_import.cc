#include "deimos/rig/mesh_import.h"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cctype>

namespace deimos::rig {

size_t ImportedScene::vertex_count() const {
  size_t n = 0;
  for (const ImportedMesh& m : meshes) n += m.positions.size();
  return n;
}

namespace {

void Collect(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent, ImportedScene& out) {
  const aiMatrix4x4 global = parent * node.mTransformation;
  aiMatrix3x3 normal_matrix(global);
  normal_matrix.Inverse().Transpose();
  for (unsigned k = 0; k < node.mNumMeshes; ++k) {
    const aiMesh& m = *scene.mMeshes[node.mMeshes[k]];
    if (!(m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    ImportedMesh mesh;
    mesh.material = static_cast<int>(m.mMaterialIndex);
    mesh.positions.reserve(m.mNumVertices);
    for (unsigned v = 0; v < m.mNumVertices; ++v) {
      const aiVector3D p = global * m.mVertices[v];
      mesh.positions.emplace_back(p.x, p.y, p.z);
      if (m.mTextureCoords[0]) mesh.uvs.emplace_back(m.mTextureCoords[0][v].x, m.mTextureCoords[0][v].y);
      if (m.mNormals) {
        aiVector3D n = normal_matrix * m.mNormals[v];
        n.Normalize();
        mesh.normals.emplace_back(n.x, n.y, n.z);
      }
    }
    for (unsigned f = 0; f < m.mNumFaces; ++f) {
      const aiFace& face = m.mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int i = 0; i < 3; ++i) mesh.indices.push_back(face.mIndices[i]);
    }
    out.meshes.push_back(std::move(mesh));
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) Collect(scene, *node.mChildren[c], global, out);
}

}  // namespace

Result<ImportedScene> ImportMeshFile(const std::filesystem::path& path) {
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path.string(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
                         aiProcess_GenSmoothNormals);
  if (!scene || !scene->mRootNode) {
    return Error{ErrorCode::kInvalidInput, path.string() + ": cannot read mesh: " + importer.GetErrorString()};
  }
  ImportedScene out;
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    ImportedMaterial material;
    aiColor4D c;
    const aiMaterial& m = *scene->mMaterials[i];
    if (m.Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) material.base_color = {c.r, c.g, c.b, c.a};
    float opacity = 1.0f;
    if (m.Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) material.base_color.w() *= opacity;
    aiString texture;
    if (m.GetTexture(aiTextureType_DIFFUSE, 0, &texture) == AI_SUCCESS && texture.length > 0 && texture.C_Str()[0] != '*') {
      std::string ref = texture.C_Str();
      if (ref.rfind("file://", 0) == 0) ref = ref.substr(7);
      material.texture_reference = ref;
      std::filesystem::path file(ref);
      if (file.is_relative()) file = path.parent_path() / file;
      std::error_code ec;
      if (std::filesystem::is_regular_file(file, ec)) material.texture = file.lexically_normal();
    }
    out.materials.push_back(material);
  }
  std::string ext = path.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  out.has_materials = ext != ".stl" && scene->mNumMaterials > 0;
  Collect(*scene, *scene->mRootNode, aiMatrix4x4(), out);
  if (out.vertex_count() == 0) {
    return Error{ErrorCode::kInvalidInput, path.string() + ": the mesh has no triangles"};
  }
  return out;
}

Result<std::vector<Eigen::Vector3f>> ImportMeshVertices(const std::filesystem::path& path) {
  auto scene = ImportMeshFile(path);
  if (!scene.ok()) return scene.error();
  std::vector<Eigen::Vector3f> out;
  out.reserve(scene->vertex_count());
  for (const ImportedMesh& m : scene->meshes) out.insert(out.end(), m.positions.begin(), m.positions.end());
  auto less = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(out.begin(), out.end(), less);
  out.erase(std::unique(out.begin(), out.end()), out.end());
  if (out.empty()) return InvalidInput(path.string() + ": no vertices");
  return out;
}

}  // namespace deimos::rig
