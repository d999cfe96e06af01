#include "deimos/rig/collisions.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "deimos/rig/mesh_import.h"
#include "deimos/rig/simplify.h"

namespace deimos::rig {

namespace {

// Union-find over vertices.
struct Sets {
  std::vector<int> parent;
  explicit Sets(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void Join(int a, int b) { parent[Find(a)] = Find(b); }
};

struct Part {
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d lo, hi;
  double size() const { return (hi - lo).norm(); }
  Eigen::Vector3d centre() const { return (lo + hi) / 2; }
};

// The connected parts of a mesh file, scaled, in the geometry frame. Vertices at the same
// place (to 1e-6 m) are one vertex, whatever the file's indexing.
std::vector<Part> ConnectedParts(const ImportedScene& scene, const Eigen::Vector3d& scale) {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<int, 3>> triangles;
  std::unordered_map<std::int64_t, int> index;  // quantized position -> vertex
  auto key = [](const Eigen::Vector3d& p) {
    const auto q = [](double v) { return static_cast<std::int64_t>(std::llround(v * 1e6)) & 0x1FFFFF; };
    return (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
  };
  for (const ImportedMesh& m : scene.meshes) {
    std::vector<int> local(m.positions.size());
    for (size_t v = 0; v < m.positions.size(); ++v) {
      const Eigen::Vector3d p = m.positions[v].cast<double>().cwiseProduct(scale);
      auto [it, added] = index.emplace(key(p), static_cast<int>(points.size()));
      if (added) points.push_back(p);
      local[v] = it->second;
    }
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      triangles.push_back({local[m.indices[t]], local[m.indices[t + 1]], local[m.indices[t + 2]]});
    }
  }
  Sets sets(static_cast<int>(points.size()));
  for (const auto& t : triangles) {
    sets.Join(t[0], t[1]);
    sets.Join(t[1], t[2]);
  }
  std::unordered_map<int, int> part_of;
  std::vector<Part> parts;
  for (const auto& t : triangles) {  // only vertices used by triangles
    for (int v : t) {
      const int root = sets.Find(v);
      auto [it, added] = part_of.emplace(root, static_cast<int>(parts.size()));
      if (added) parts.push_back({{}, Eigen::Vector3d::Constant(INFINITY), Eigen::Vector3d::Constant(-INFINITY)});
      parts[it->second].points.push_back(points[v]);
    }
  }
  for (Part& p : parts) {
    std::sort(p.points.begin(), p.points.end(), [](const auto& a, const auto& b) {
      return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
    });
    p.points.erase(std::unique(p.points.begin(), p.points.end()), p.points.end());
    for (const auto& q : p.points) {
      p.lo = p.lo.cwiseMin(q);
      p.hi = p.hi.cwiseMax(q);
    }
  }
  return parts;
}

}  // namespace

Result<std::shared_ptr<const model::RobotModel>> DeriveCollisions(const model::RobotModel& robot,
                                                                  const CollisionOptions& options, Diagnostics& diagnostics,
                                                                  CollisionStats* stats) {
  CollisionStats local_stats;
  CollisionStats& st = stats ? *stats : local_stats;
  model::RobotModelBuilder builder(robot.name(), robot.source());
  for (const model::Link& link : robot.links()) {
    model::LinkSpec spec{link.name, link.inertial, link.visuals, link.collisions, link.source_line};
    if (link.collisions.empty() && !link.visuals.empty()) {
      for (const model::Visual& v : link.visuals) {
        const model::Geometry& g = v.geometry;
        if (g.type != model::GeometryType::kMesh) {
          spec.collisions.push_back({v.name, v.X_LG, g});
          ++st.primitives;
          continue;
        }
        if (g.missing || g.mesh_path.empty()) continue;  // reported when the model was loaded
        auto scene = ImportMeshFile(g.mesh_path);
        if (!scene.ok()) {
          diagnostics.Warning(robot.source().string(), link.source_line,
                              "link '" + link.name + "': no collision geometry from " + g.mesh_path.string() + ": " +
                                  scene.error().message);
          continue;
        }
        ++st.meshes;
        std::vector<Part> parts = ConnectedParts(*scene, g.mesh_scale);
        // Screws and seams out; the largest parts kept; the rest joins the nearest kept part.
        const size_t before = parts.size();
        parts.erase(std::remove_if(parts.begin(), parts.end(), [&](const Part& p) { return p.size() < options.min_part_size; }),
                    parts.end());
        st.parts_dropped += static_cast<int>(before - parts.size());
        std::sort(parts.begin(), parts.end(), [](const Part& a, const Part& b) { return a.size() > b.size(); });
        const size_t keep = std::min(parts.size(), static_cast<size_t>(std::max(1, options.max_parts_per_mesh)));
        for (size_t k = keep; k < parts.size(); ++k) {
          size_t nearest = 0;
          for (size_t j = 1; j < keep; ++j) {
            if ((parts[j].centre() - parts[k].centre()).squaredNorm() < (parts[nearest].centre() - parts[k].centre()).squaredNorm()) {
              nearest = j;
            }
          }
          parts[nearest].points.insert(parts[nearest].points.end(), parts[k].points.begin(), parts[k].points.end());
          ++st.parts_merged;
        }
        parts.resize(keep);
        for (size_t k = 0; k < parts.size(); ++k) {
          FittedPrimitive fit = FitPrimitive(parts[k].points);
          model::Geometry& pg = fit.geometry;
          if (pg.type == model::GeometryType::kBox) pg.box_size = pg.box_size.cwiseMax(options.min_thickness);
          if (pg.type == model::GeometryType::kCylinder) pg.length = std::max(pg.length, options.min_thickness);
          pg.radius = pg.type == model::GeometryType::kBox ? 0 : std::max(pg.radius, options.min_thickness / 2);
          spec.collisions.push_back({v.name + "/" + std::to_string(k), v.X_LG * fit.X_GP, pg});
          ++st.primitives;
        }
      }
      if (!spec.collisions.empty()) ++st.links;
    }
    builder.AddLink(std::move(spec));
  }
  for (const model::Joint& j : robot.joints()) {
    model::JointSpec spec;
    spec.name = j.name;
    spec.type = j.type;
    spec.parent = robot.link(j.parent_link).name;
    spec.child = robot.link(j.child_link).name;
    spec.X_PJ = j.X_PJ;
    spec.axis = j.axis;
    spec.limits = j.limits;
    spec.dynamics = j.dynamics;
    if (j.mimic) {
      spec.mimic_joint = robot.joint(j.mimic->leader).name;
      spec.mimic_multiplier = j.mimic->multiplier;
      spec.mimic_offset = j.mimic->offset;
    }
    spec.source_line = j.source_line;
    builder.AddJoint(std::move(spec));
  }
  Diagnostics rebuild;  // the model was validated when it was loaded; its warnings were reported then
  auto built = std::move(builder).Build(rebuild);
  if (!built.ok()) return built.error();
  return *built;
}

}  // namespace deimos::rig
