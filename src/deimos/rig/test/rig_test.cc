// Mesh import and `simplify`: fitted primitives enclose real meshes; the project's PR2 is
// reproducible from the real one.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <numbers>
#include <random>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/rig/decimate.h"
#include "deimos/rig/mesh_import.h"
#include "deimos/rig/simplify.h"
#include "deimos/rig/tessellate.h"

namespace deimos::rig {
namespace {

namespace fs = std::filesystem;

std::vector<Eigen::Vector3d> Transformed(std::vector<Eigen::Vector3d> pts, const RigidTransform& X) {
  for (auto& p : pts) p = X * p;
  return pts;
}

// True if every point lies inside the primitive (with tolerance `tol`, metres).
bool Encloses(const FittedPrimitive& fit, const std::vector<Eigen::Vector3d>& pts, double tol) {
  const RigidTransform X_PG = fit.X_GP.inverse();
  for (const Eigen::Vector3d& p_G : pts) {
    const Eigen::Vector3d p = X_PG * p_G;
    switch (fit.geometry.type) {
      case model::GeometryType::kBox:
        if ((p.cwiseAbs() - fit.geometry.box_size / 2).maxCoeff() > tol) return false;
        break;
      case model::GeometryType::kCylinder:
        if (p.head<2>().norm() > fit.geometry.radius + tol || std::abs(p.z()) > fit.geometry.length / 2 + tol) return false;
        break;
      case model::GeometryType::kSphere:
        if (p.norm() > fit.geometry.radius + tol) return false;
        break;
      default:
        return false;
    }
  }
  return true;
}

TEST(FitPrimitiveTest, RecognisesBoxesCylindersAndSpheres) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  const RigidTransform X = MakeTransformRpy({0.3, -0.2, 1.0}, {0.2, 0.5, -0.7});
  std::vector<Eigen::Vector3d> box, cylinder, sphere;
  for (double sx : {-1, 1}) for (double sy : {-1, 1}) for (double sz : {-1, 1}) box.emplace_back(0.4 * sx, 0.1 * sy, 0.05 * sz);
  for (int i = 0; i < 400; ++i) {
    const double a = 2 * std::numbers::pi * i / 400;
    cylinder.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), i % 2 ? 0.3 : -0.3);
    Eigen::Vector3d s(u(rng), u(rng), u(rng));
    sphere.push_back(0.2 * s.normalized());
  }
  FittedPrimitive b = FitPrimitive(Transformed(box, X));
  EXPECT_EQ(b.geometry.type, model::GeometryType::kBox);
  EXPECT_NEAR(b.volume, 0.8 * 0.2 * 0.1, 1e-9);
  EXPECT_TRUE(Encloses(b, Transformed(box, X), 1e-9));
  FittedPrimitive c = FitPrimitive(Transformed(cylinder, X));
  EXPECT_EQ(c.geometry.type, model::GeometryType::kCylinder);
  EXPECT_NEAR(c.geometry.radius, 0.05, 1e-3);
  EXPECT_NEAR(c.geometry.length, 0.6, 1e-6);
  EXPECT_TRUE(Encloses(c, Transformed(cylinder, X), 1e-9));
  FittedPrimitive s = FitPrimitive(sphere);
  EXPECT_EQ(s.geometry.type, model::GeometryType::kSphere);
  EXPECT_NEAR(s.geometry.radius, 0.2, 1e-3);
  EXPECT_THROW(FitPrimitive({}), std::invalid_argument);
}

TEST(MeshImportTest, ColladaUnitsApplyAndUpAxisIsIgnored) {
  // A triangle 1000 mm along x, declared Y_UP: it must come out 1 m along x, not rotated.
  const fs::path dir = deimos::testing::TempDir("collada");
  std::ofstream(dir / "tri.dae") << R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 1000 0 0 0 0 500</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>)";
  auto scene = ImportMeshFile(dir / "tri.dae");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  ASSERT_EQ(scene->vertex_count(), 3u);
  Eigen::Vector3f hi = Eigen::Vector3f::Zero();
  for (const auto& p : scene->meshes[0].positions) hi = hi.cwiseMax(p);
  EXPECT_NEAR(hi.x(), 1.0f, 1e-6);
  EXPECT_NEAR(hi.y(), 0.0f, 1e-6);
  EXPECT_NEAR(hi.z(), 0.5f, 1e-6);
}

TEST(MeshImportTest, RealPr2ForearmDeclaresYUpButPointsAlongX) {
  const fs::path mesh = deimos::testing::SharedDir() / "robots/pr2_description/meshes/forearm_v0/forearm.dae";
  auto scene = ImportMeshFile(mesh);
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9), hi = -lo;
  for (const auto& m : scene->meshes) {
    for (const auto& p : m.positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  const Eigen::Vector3f extent = hi - lo;
  EXPECT_GT(extent.x(), 2 * extent.y());
  EXPECT_GT(extent.x(), 2 * extent.z());
  EXPECT_NEAR(extent.x(), 0.26, 0.03) << "the PR2 forearm mesh is about 26 cm long";
}

TEST(MeshImportTest, BadMeshGivesAClearError) {
  const fs::path dir = deimos::testing::TempDir("badmesh");
  std::ofstream(dir / "broken.stl") << "this is not an STL file";
  auto scene = ImportMeshFile(dir / "broken.stl");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(scene.error().message.rfind((dir / "broken.stl").string() + ": cannot read mesh: ", 0), 0u)
      << scene.error().message;
}

TEST(SimplifyTest, EveryPrimitiveEnclosesItsMeshOnTheRealPr2) {
  const fs::path shared = deimos::testing::SharedDir();
  model::UrdfLoadOptions options;
  options.package_path = {shared / "robots"};
  Diagnostics d;
  auto pr2 = model::LoadUrdfFile(shared / deimos::testing::kSharedRobots[0].path, options, d);
  ASSERT_TRUE(pr2.ok()) << d.Format();
  int checked = 0;
  auto check = [&](const std::string& link, const model::Geometry& g) {
    if (g.type != model::GeometryType::kMesh) return;
    auto scene = ImportMeshFile(g.mesh_path);
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    std::vector<Eigen::Vector3d> pts;
    for (const auto& m : scene->meshes) {
      for (const auto& p : m.positions) pts.push_back(p.cast<double>().cwiseProduct(g.mesh_scale));
    }
    const FittedPrimitive fit = FitPrimitive(pts);
    EXPECT_TRUE(Encloses(fit, pts, 1e-6)) << link;
    ++checked;
  };
  for (const model::Link& link : (*pr2)->links()) {
    for (const model::Visual& v : link.visuals) check(link.name, v.geometry);
    for (const model::Collision& c : link.collisions) check(link.name, c.geometry);
  }
  EXPECT_EQ(checked, 83);
}

TEST(SimplifyTest, CommittedPr2IsWhatSimplifyProduces) {
  const fs::path shared = deimos::testing::SharedDir();
  const fs::path committed = deimos::testing::SourceDir() / "robots/pr2/pr2.urdf";
  std::ifstream in(committed);
  std::stringstream text;
  text << in.rdbuf();
  const std::string want = text.str();
  // The note line ("Source: ...") is the one extra header line scripts/make-robots passes.
  const std::string marker = "\n  Source: ";
  const size_t note_at = want.find(marker);
  ASSERT_NE(note_at, std::string::npos);
  // scripts/make-robots' options.
  SimplifyOptions options;
  options.package_path = {shared / "robots"};
  options.repair_inertias = true;
  options.decimate = 0.2;
  options.mesh_dir = deimos::testing::TempDir("pr2_meshes");
  options.mesh_uri = "meshes/";
  options.note = want.substr(note_at + 3, want.find('\n', note_at + 1) - note_at - 3);
  Diagnostics d;
  SimplifyStats stats;
  auto got = SimplifyUrdf(shared / deimos::testing::kSharedRobots[0].path, options, d, &stats);
  ASSERT_TRUE(got.ok()) << d.Format();
  EXPECT_EQ(stats.meshes_missing, 0);
  EXPECT_EQ(stats.meshes_replaced + stats.visuals_decimated, 83);
  EXPECT_EQ(stats.visuals_decimated, 46) << "every visual mesh kept as a mesh";
  EXPECT_EQ(stats.meshes_replaced, 37) << "every collision mesh a primitive";
  EXPECT_EQ(stats.inertias_repaired, 2);  // sensor_mount_link and double_stereo_link
  EXPECT_TRUE(*got == want) << "robots/pr2/pr2.urdf is stale: run scripts/make-robots";
  // The meshes too, file for file: the visuals the project serves are this tool's, from the
  // real PR2's, within the size budget (docs/worlds.md: 2.5 MB with the textures).
  auto read = [](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  const fs::path committed_meshes = committed.parent_path() / "meshes";
  std::set<std::string> made, shipped;
  for (const auto& e : fs::directory_iterator(options.mesh_dir)) made.insert(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(committed_meshes)) shipped.insert(e.path().filename().string());
  EXPECT_EQ(made, shipped) << "robots/pr2/meshes is stale: run scripts/make-robots";
  size_t bytes = 0;
  for (const std::string& name : made) {
    if (!shipped.count(name)) continue;
    EXPECT_TRUE(read(options.mesh_dir / name) == read(committed_meshes / name)) << name << " is stale: run scripts/make-robots";
    bytes += fs::file_size(committed_meshes / name);
  }
  EXPECT_EQ(bytes, stats.bytes_written);
  EXPECT_LT(bytes, 2500000u);
  EXPECT_LT(stats.triangles_after, stats.triangles_before * 0.3);
  EXPECT_EQ(want.find("package://"), std::string::npos);
  // The project's PR2 loads without a single warning.
  Diagnostics committed_d;
  model::UrdfLoadOptions load;
  load.resolve_resources = false;
  ASSERT_TRUE(model::LoadUrdfFile(committed, load, committed_d).ok());
  EXPECT_TRUE(committed_d.empty()) << committed_d.Format();
}

TEST(SimplifyTest, MissingMeshIsLeftOutWithAWarning) {
  const fs::path dir = deimos::testing::TempDir("simplify");
  std::ofstream(dir / "r.urdf") << "<robot name=\"r\">\n  <link name=\"a\">\n    <visual><geometry><mesh filename=\"gone.stl\"/>"
                                   "</geometry></visual>\n    <visual><geometry><box size=\"1 1 1\"/></geometry></visual>\n"
                                   "  </link>\n</robot>\n";
  Diagnostics d;
  SimplifyStats stats;
  auto out = SimplifyUrdf(dir / "r.urdf", {}, d, &stats);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(stats.meshes_missing, 1);
  EXPECT_NE(out->find("<box size=\"1 1 1\"/>"), std::string::npos);
  EXPECT_EQ(out->find("<mesh"), std::string::npos);
  Diagnostics reload;
  EXPECT_TRUE(model::LoadUrdfString(*out, dir / "out.urdf", {}, reload).ok()) << reload.Format();
}

// The largest distance from any point of `a` to the surface of `b` (over b's triangles), m.
double Deviation(const ImportedMesh& a, const ImportedMesh& b) {
  double worst = 0;
  for (const Eigen::Vector3f& pf : a.positions) {
    const Eigen::Vector3d p = pf.cast<double>();
    double best = INFINITY;
    for (size_t f = 0; f + 2 < b.indices.size(); f += 3) {
      const Eigen::Vector3d u = b.positions[b.indices[f]].cast<double>(), v = b.positions[b.indices[f + 1]].cast<double>(),
                            w = b.positions[b.indices[f + 2]].cast<double>();
      // Distance to the triangle: the plane's if the projection is inside, else the edges'.
      const Eigen::Vector3d n = (v - u).cross(w - u);
      auto edge = [&](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
        const double t = std::clamp((p - x).dot(y - x) / std::max(1e-18, (y - x).squaredNorm()), 0.0, 1.0);
        return (x + t * (y - x) - p).norm();
      };
      double d = std::min({edge(u, v), edge(v, w), edge(w, u)});
      if (n.squaredNorm() > 1e-24) {
        const Eigen::Vector3d q = p - n.dot(p - u) / n.squaredNorm() * n;
        const bool inside = (v - u).cross(q - u).dot(n) >= 0 && (w - v).cross(q - v).dot(n) >= 0 && (u - w).cross(q - w).dot(n) >= 0;
        if (inside) d = std::min(d, (q - p).norm());
      }
      best = std::min(best, d);
    }
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(DecimateTest, FewerTrianglesOnTheSameSurface) {
  model::Geometry g;
  g.type = model::GeometryType::kSphere;
  g.radius = 0.1;
  ImportedMesh sphere = Tessellate(g, 64);
  sphere.uvs.clear();  // positions and normals only, as an STL's facets
  const DecimateResult d = DecimateMesh(sphere, 0.1, 0.02);
  EXPECT_EQ(d.triangles_before, sphere.indices.size() / 3);
  EXPECT_LE(d.triangles_after, d.triangles_before / 10 + 1);
  EXPECT_GT(d.triangles_after, 50u) << "a sphere is still round";
  EXPECT_LE(d.error, 0.02);
  // The vertices are compacted (every one used), attributes kept alongside.
  std::vector<bool> used(d.mesh.positions.size());
  for (unsigned i : d.mesh.indices) used.at(i) = true;
  EXPECT_TRUE(std::all_of(used.begin(), used.end(), [](bool u) { return u; }));
  ASSERT_TRUE(sphere.uvs.empty());
  EXPECT_TRUE(d.mesh.normals.empty()) << "welded by position, without UVs: the reader makes smooth normals";
  // With texture coordinates, they and the normals stay with their vertices.
  ImportedMesh textured = sphere;
  for (const Eigen::Vector3f& p : sphere.positions) textured.uvs.emplace_back(p.x() + 0.5f, p.y() + 0.5f);
  const DecimateResult t = DecimateMesh(textured, 0.1, 0.02);
  ASSERT_EQ(t.mesh.uvs.size(), t.mesh.positions.size());
  ASSERT_EQ(t.mesh.normals.size(), t.mesh.positions.size());
  for (size_t i = 0; i < t.mesh.positions.size(); ++i) {
    EXPECT_FLOAT_EQ(t.mesh.uvs[i].x(), t.mesh.positions[i].x() + 0.5f);
    EXPECT_NEAR(t.mesh.normals[i].dot(t.mesh.positions[i].normalized()), 1.0, 1e-3);
  }
  // Every kept vertex is on the sphere, and no vertex of the original is further from the new
  // surface than twice the error asked for, of the 0.2 m extent (meshoptimizer's measure is a
  // quadric one, not the largest distance).
  for (const Eigen::Vector3f& p : d.mesh.positions) EXPECT_NEAR(p.norm(), 0.1, 1e-6);
  EXPECT_LT(Deviation(sphere, d.mesh), 2 * 0.02 * 0.2);
  // Keeping everything keeps every triangle; a bad share is refused.
  const DecimateResult all = DecimateMesh(sphere, 1.0);
  EXPECT_EQ(all.triangles_after, all.triangles_before);
  EXPECT_LT(Deviation(sphere, all.mesh), 1e-9);
  EXPECT_THROW(DecimateMesh(sphere, 0.0), std::invalid_argument);
  EXPECT_THROW(DecimateMesh(sphere, 1.5), std::invalid_argument);
}

TEST(DecimateTest, AnObjReadsBackAsWritten) {
  // The PR2's shoulder, textured: decimated, written, read again through assimp.
  const fs::path dae = deimos::testing::SharedDir() / "robots/pr2_description/meshes/shoulder_v0/shoulder_pan.dae";
  auto scene = ImportMeshFile(dae);
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  ASSERT_FALSE(scene->materials.empty());
  ImportedScene small = *scene;
  for (ImportedMesh& m : small.meshes) m = DecimateMesh(m, 0.3).mesh;
  const fs::path dir = deimos::testing::TempDir("decimate");
  std::map<fs::path, std::string> textures;
  auto bytes = WriteObj(small, dir / "shoulder_pan.obj", textures);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  EXPECT_GT(*bytes, fs::file_size(dir / "shoulder_pan.obj"));
  auto back = ImportMeshFile(dir / "shoulder_pan.obj");
  ASSERT_TRUE(back.ok()) << back.error().message;
  size_t triangles = 0, back_triangles = 0;
  for (const ImportedMesh& m : small.meshes) triangles += m.indices.size() / 3;
  for (const ImportedMesh& m : back->meshes) back_triangles += m.indices.size() / 3;
  EXPECT_EQ(back_triangles, triangles);
  // The same surface (to the 1 um the file keeps) and the texture found beside it.
  ImportedMesh all, all_back;
  for (const ImportedMesh& m : small.meshes) all.positions.insert(all.positions.end(), m.positions.begin(), m.positions.end());
  for (const ImportedMesh& m : back->meshes) {
    const auto base = static_cast<std::uint32_t>(all_back.positions.size());
    all_back.positions.insert(all_back.positions.end(), m.positions.begin(), m.positions.end());
    for (auto i : m.indices) all_back.indices.push_back(base + i);
  }
  EXPECT_LT(Deviation(all, all_back), 2e-6);
  const auto textured = std::find_if(back->materials.begin(), back->materials.end(), [](const ImportedMaterial& m) { return !m.texture.empty(); });
  ASSERT_NE(textured, back->materials.end()) << "the texture is kept";
  EXPECT_EQ(textured->texture.parent_path(), dir.lexically_normal());
  EXPECT_EQ(textures.size(), 1u);
  // A folder that cannot be written is named.
  auto bad = WriteObj(small, dir / "no/such/dir/x.obj", textures);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("no/such/dir/x.obj"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace deimos::rig
