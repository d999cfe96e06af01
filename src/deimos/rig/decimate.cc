#include "deimos/rig/decimate.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <stdexcept>

namespace deimos::rig {

namespace fs = std::filesystem;

namespace {

constexpr size_t kMinTriangles = 12;

template <typename T>
std::vector<T> Remapped(const std::vector<T>& values, const std::vector<unsigned>& remap, size_t count) {
  if (values.empty()) return {};
  std::vector<T> out(count);
  meshopt_remapVertexBuffer(out.data(), values.data(), values.size(), sizeof(T), remap.data());
  return out;
}

}  // namespace

std::string NameInFolder(const fs::path& source, const std::string& extension, std::map<fs::path, std::string>& names) {
  if (auto it = names.find(source); it != names.end()) return it->second;
  std::set<std::string> taken;
  for (const auto& [file, name] : names) taken.insert(name);
  std::string name = source.stem().string() + extension;
  for (int k = 2; taken.count(name); ++k) name = source.stem().string() + "_" + std::to_string(k) + extension;
  return names[source] = name;
}

DecimateResult DecimateMesh(const ImportedMesh& mesh, double keep, double max_error) {
  if (!(keep > 0 && keep <= 1)) throw std::invalid_argument("DecimateMesh(): keep must be in (0, 1]");
  if (!(max_error >= 0)) throw std::invalid_argument("DecimateMesh(): max_error must not be negative");
  DecimateResult r;
  r.triangles_before = mesh.indices.size() / 3;
  if (mesh.uvs.empty() && !mesh.normals.empty()) {
    // Without texture coordinates only the normals keep vertices apart (an STL's facets: every
    // triangle its own, all borders, nothing to collapse): weld by position, and leave the
    // normals to the reader (smooth ones, as for any mesh without).
    ImportedMesh welded;
    welded.positions = mesh.positions;
    welded.indices = mesh.indices;
    welded.material = mesh.material;
    std::vector<unsigned> remap(mesh.positions.size());
    const size_t unique = meshopt_generateVertexRemap(remap.data(), mesh.indices.data(), mesh.indices.size(),
                                                      mesh.positions.data(), mesh.positions.size(), sizeof(Eigen::Vector3f));
    meshopt_remapIndexBuffer(welded.indices.data(), mesh.indices.data(), mesh.indices.size(), remap.data());
    welded.positions = Remapped(mesh.positions, remap, unique);
    r = DecimateMesh(welded, keep, max_error);
    r.triangles_before = mesh.indices.size() / 3;
    return r;
  }
  const size_t target = std::max(kMinTriangles, static_cast<size_t>(std::lround(keep * r.triangles_before))) * 3;
  std::vector<unsigned> indices(mesh.indices.size());
  float error = 0;
  size_t count = mesh.indices.size();
  if (target < mesh.indices.size()) {
    count = meshopt_simplify(indices.data(), mesh.indices.data(), mesh.indices.size(), mesh.positions[0].data(),
                             mesh.positions.size(), sizeof(Eigen::Vector3f), target, static_cast<float>(max_error), 0,
                             &error);
  } else {
    std::copy(mesh.indices.begin(), mesh.indices.end(), indices.begin());
  }
  indices.resize(count);
  std::vector<unsigned> remap(mesh.positions.size());
  const size_t vertices = meshopt_optimizeVertexFetchRemap(remap.data(), indices.data(), indices.size(), mesh.positions.size());
  meshopt_remapIndexBuffer(indices.data(), indices.data(), indices.size(), remap.data());
  r.mesh.positions = Remapped(mesh.positions, remap, vertices);
  r.mesh.normals = Remapped(mesh.normals, remap, vertices);
  r.mesh.uvs = Remapped(mesh.uvs, remap, vertices);
  r.mesh.indices = std::move(indices);
  r.mesh.material = mesh.material;
  r.triangles_after = r.mesh.indices.size() / 3;
  r.error = error;
  return r;
}

Result<size_t> WriteObj(const ImportedScene& scene, const fs::path& obj, std::map<fs::path, std::string>& textures) {
  fs::path mtl = obj;
  mtl.replace_extension(".mtl");
  std::ofstream out(obj, std::ios::binary), lib(mtl, std::ios::binary);
  if (!out) return Error{ErrorCode::kIo, obj.string() + ": cannot write"};
  if (!lib) return Error{ErrorCode::kIo, mtl.string() + ": cannot write"};
  char line[160];
  out << "# written by deimos simplify --decimate\nmtllib " << mtl.filename().string() << "\n";
  size_t copied = 0;
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const ImportedMaterial& m = scene.materials[i];
    std::snprintf(line, sizeof line, "newmtl m%zu\nKd %.4f %.4f %.4f\nd %.4f\n", i, m.base_color.x(), m.base_color.y(),
                  m.base_color.z(), m.base_color.w());
    lib << line;
    if (m.texture.empty()) continue;
    const bool fresh = !textures.count(m.texture);
    const std::string name = NameInFolder(m.texture, m.texture.extension().string(), textures);
    lib << "map_Kd " << name << "\n";
    if (!fresh) continue;
    std::error_code ec;
    fs::copy_file(m.texture, obj.parent_path() / name, fs::copy_options::overwrite_existing, ec);
    if (!ec) {  // a copy of a read-only original can be written over next time
      fs::permissions(obj.parent_path() / name, fs::perms::owner_write, fs::perm_options::add, ec);
    }
    if (ec) return Error{ErrorCode::kIo, (obj.parent_path() / name).string() + ": cannot write: " + ec.message()};
    copied += fs::file_size(m.texture, ec);
  }
  size_t v0 = 1, t0 = 1, n0 = 1;  // OBJ indices count from 1 over the whole file, per kind
  for (size_t k = 0; k < scene.meshes.size(); ++k) {
    const ImportedMesh& m = scene.meshes[k];
    out << "g mesh" << k << "\n";
    if (m.material >= 0) out << "usemtl m" << m.material << "\n";
    for (const Eigen::Vector3f& p : m.positions) {
      std::snprintf(line, sizeof line, "v %.6g %.6g %.6g\n", p.x(), p.y(), p.z());
      out << line;
    }
    for (const Eigen::Vector2f& t : m.uvs) {
      std::snprintf(line, sizeof line, "vt %.5g %.5g\n", t.x(), t.y());
      out << line;
    }
    for (const Eigen::Vector3f& n : m.normals) {
      std::snprintf(line, sizeof line, "vn %.4g %.4g %.4g\n", n.x(), n.y(), n.z());
      out << line;
    }
    const bool uv = !m.uvs.empty(), normal = !m.normals.empty();
    for (size_t f = 0; f + 2 < m.indices.size(); f += 3) {
      out << "f";
      for (int c = 0; c < 3; ++c) {
        const size_t i = m.indices[f + c], v = v0 + i, t = t0 + i, n = n0 + i;
        if (uv && normal) {
          std::snprintf(line, sizeof line, " %zu/%zu/%zu", v, t, n);
        } else if (normal) {
          std::snprintf(line, sizeof line, " %zu//%zu", v, n);
        } else if (uv) {
          std::snprintf(line, sizeof line, " %zu/%zu", v, t);
        } else {
          std::snprintf(line, sizeof line, " %zu", v);
        }
        out << line;
      }
      out << "\n";
    }
    v0 += m.positions.size();
    t0 += m.uvs.size();
    n0 += m.normals.size();
  }
  out.flush();
  lib.flush();
  if (!out || !lib) return Error{ErrorCode::kIo, obj.string() + ": cannot write"};
  return static_cast<size_t>(out.tellp()) + static_cast<size_t>(lib.tellp()) + copied;
}

}  // namespace deimos::rig
