// glTF export, proven by real consumers: the Khronos glTF validator and three.js's GLTFLoader
// (under Node, web/test/check_glb.mjs); structure read back with tinygltf.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "deimos/common/random.h"
#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/rig/gltf_export.h"
#include "deimos/rig/tessellate.h"

namespace deimos::rig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::shared_ptr<const model::RobotModel> Load(const fs::path& path) {
  const fs::path shared = deimos::testing::SharedDir();
  model::UrdfLoadOptions options;
  options.package_path = {shared / "robots", shared / "worlds"};
  Diagnostics d;
  auto r = model::LoadUrdfFile(path, options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return r.ok() ? *r : nullptr;
}

fs::path Write(const std::string& bytes, const std::string& name) {
  const fs::path file = deimos::testing::TempDir("glb") / name;
  std::ofstream(file, std::ios::binary) << bytes;
  return file;
}

// Runs the Node checker; returns its JSON report.
json Check(const fs::path& glb, const json& pose = nullptr) {
  std::string command = "node " + (deimos::testing::SourceDir() / "web/test/check_glb.mjs").string() + " " + glb.string();
  if (!pose.is_null()) {
    const fs::path pose_file = glb.parent_path() / "pose.json";
    std::ofstream(pose_file) << pose.dump();
    command += " " + pose_file.string();
  }
  const auto run = deimos::testing::RunCommand(command);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  const std::string& out = run.out;
  try {
    return json::parse(out);
  } catch (const std::exception&) {
    ADD_FAILURE() << "check_glb.mjs printed: " << out.substr(0, 2000) << run.err.substr(0, 2000);
    return json::object();
  }
}

struct Subject {
  std::string name;
  fs::path urdf;
};

std::vector<Subject> Subjects() {
  std::vector<Subject> out;
  for (const auto& r : deimos::testing::kSharedRobots) out.push_back({r.name, fs::path(r.path)});
  out.push_back({"project_pr2", deimos::testing::SourceDir() / "robots/pr2/pr2.urdf"});
  out.push_back({"project_kitchen", deimos::testing::SourceDir() / "worlds/kitchen/kitchen.urdf"});
  for (const char* object : {"cup", "bowl", "spoon"}) {
    out.push_back({std::string("project_") + object,
                   deimos::testing::SourceDir() / "worlds/kitchen/objects" / (std::string(object) + ".urdf")});
  }
  return out;
}

class ExportEveryRobot : public ::testing::TestWithParam<Subject> {};

TEST_P(ExportEveryRobot, ValidatorReportsNothingAndThreeJsFindsOneSkeleton) {
  const fs::path urdf = GetParam().urdf.is_absolute() ? GetParam().urdf : deimos::testing::SharedDir() / GetParam().urdf;
  auto robot = Load(urdf);
  ASSERT_NE(robot, nullptr);
  Diagnostics d;
  GltfExportStats stats;
  auto glb = ExportGlb(*robot, {}, d, &stats);
  ASSERT_TRUE(glb.ok()) << glb.error().message;
  EXPECT_EQ(d.Count(Severity::kWarning), 0) << d.Format();
  const json report = Check(Write(*glb, GetParam().name + ".glb"));
  EXPECT_EQ(report["validator"]["errors"], 0) << report["validator"].dump(2);
  EXPECT_EQ(report["validator"]["warnings"], 0) << report["validator"].dump(2);
  EXPECT_EQ(report["three"]["skeletons"], 1);
  ASSERT_EQ(report["three"]["bones"].size(), static_cast<size_t>(robot->num_links()));
  for (int l = 0; l < robot->num_links(); ++l) EXPECT_EQ(report["three"]["bones"][l], robot->link(l).name);
  EXPECT_EQ(stats.links, robot->num_links());
  EXPECT_GT(stats.vertices, 0);
}

INSTANTIATE_TEST_SUITE_P(Shared, ExportEveryRobot, ::testing::ValuesIn(Subjects()),
                         [](const auto& info) { return info.param.name; });

std::vector<double> RandomQ(const model::RobotModel& m, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<double> q(m.num_dofs());
  for (int i = 0; i < m.num_dofs(); ++i) {
    const model::Dof& d = m.dofs()[i];
    q[i] = d.bounded ? rng.Uniform(d.lower, d.upper) : rng.Uniform(-3, 3);
  }
  return q;
}

// three.js bone world positions (ROS frame) against our FK, for every link.
void ExpectPositionsMatchFk(const model::RobotModel& m, const std::vector<double>& q, const json& positions) {
  kinematics::KinematicsData data(m);
  kinematics::ForwardKinematics(m, data, q);
  for (int l = 0; l < m.num_links(); ++l) {
    const json& p = positions[m.link(l).name];
    ASSERT_TRUE(p.is_array()) << m.link(l).name;
    const Eigen::Vector3d three(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    EXPECT_LT((three - data.X_WL(l).translation()).norm(), 1e-5) << m.link(l).name;
  }
}

TEST(GltfExportTest, JointMetadataDrivesTheSkeletonToOurFk) {
  for (int r : {0, 1, 5}) {  // PR2 (mimic joints, continuous), Panda, TIAGo dual
    auto robot = Load(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[r].path);
    ASSERT_NE(robot, nullptr);
    Diagnostics d;
    auto glb = ExportGlb(*robot, {}, d);
    ASSERT_TRUE(glb.ok());
    const std::vector<double> q = RandomQ(*robot, 40 + r);
    json pose = json::object();
    for (int i = 0; i < robot->num_dofs(); ++i) pose[robot->dofs()[i].name] = q[i];
    const json report = Check(Write(*glb, "driven.glb"), pose);
    SCOPED_TRACE(robot->name());
    ExpectPositionsMatchFk(*robot, q, report["three"]["positions"]);
  }
}

TEST(GltfExportTest, PoseOptionSetsTheRestPose) {
  auto robot = Load(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path);
  GltfExportOptions options;
  options.q = RandomQ(*robot, 7);
  Diagnostics d;
  auto glb = ExportGlb(*robot, options, d);
  ASSERT_TRUE(glb.ok());
  const json report = Check(Write(*glb, "posed.glb"));
  EXPECT_EQ(report["validator"]["errors"], 0);
  ExpectPositionsMatchFk(*robot, options.q, report["three"]["positions"]);
  options.q.pop_back();
  EXPECT_THROW(ExportGlb(*robot, options, d), std::invalid_argument);
}

TEST(GltfExportTest, ChildMeshesAndSweep) {
  auto robot = Load(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path);
  GltfExportOptions options;
  options.child_meshes = true;
  options.sweep = true;
  Diagnostics d;
  auto glb = ExportGlb(*robot, options, d);
  ASSERT_TRUE(glb.ok());
  const json report = Check(Write(*glb, "child.glb"));
  EXPECT_EQ(report["validator"]["errors"], 0) << report["validator"].dump(2);
  EXPECT_EQ(report["validator"]["warnings"], 0) << report["validator"].dump(2);
  EXPECT_EQ(report["three"]["skinned_meshes"], 0);
  ASSERT_EQ(report["three"]["animations"].size(), 1u);
  EXPECT_EQ(report["three"]["animations"][0]["name"], "sweep");
  EXPECT_NEAR(report["three"]["animations"][0]["duration"].get<double>(), 2.0 * robot->num_dofs() - 1.0 / 30, 1e-3);
}

// Read back with tinygltf (a third-party reader) for what the Node checks do not show.
tinygltf::Model ReadBack(const std::string& glb) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned>(glb.size())))
      << err;
  return model;
}

const float* AccessorData(const tinygltf::Model& m, int accessor) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  return reinterpret_cast<const float*>(m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset);
}

TEST(GltfExportTest, StructureRootConversionBindMatricesAndNames) {
  auto robot = Load(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path);
  Diagnostics d;
  auto glb = ExportGlb(*robot, {}, d);
  const tinygltf::Model m = ReadBack(*glb);
  // Root link node: only the z-up -> y-up rotation.
  ASSERT_EQ(m.nodes[0].name, "base_footprint");
  ASSERT_EQ(m.nodes[0].rotation.size(), 4u);
  EXPECT_NEAR(m.nodes[0].rotation[0], -std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(m.nodes[0].rotation[3], std::sqrt(0.5), 1e-12);
  EXPECT_TRUE(m.nodes[0].translation.empty());
  // Mesh node names never equal bone names.
  std::set<std::string> links;
  for (const auto& l : robot->links()) links.insert(l.name);
  for (const auto& node : m.nodes) {
    if (node.mesh >= 0) {
      EXPECT_FALSE(links.count(node.name)) << node.name;
    }
  }
  // Inverse bind matrices are the inverse global joint transforms (root conversion included).
  ASSERT_EQ(m.skins.size(), 1u);
  const float* ibm = AccessorData(m, m.skins[0].inverseBindMatrices);
  kinematics::KinematicsData fk(*robot);
  kinematics::ForwardKinematics(*robot, fk, robot->ZeroConfiguration());
  RigidTransform C = RigidTransform::Identity();
  C.linear() = Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int l = 0; l < robot->num_links(); ++l) {
    Eigen::Matrix4d M;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) M(r, c) = ibm[16 * l + 4 * c + r];
    }
    const Eigen::Matrix4d global = (C * fk.X_WL(l)).matrix();
    EXPECT_LT((M * global - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-5) << robot->link(l).name;
  }
  // Joint metadata: a continuous joint has no limits, a mimic joint names its leader.
  const auto& forearm = m.nodes[*robot->FindLink("r_forearm_roll_link")].extras.Get("joint");
  EXPECT_EQ(forearm.Get("type").Get<std::string>(), "continuous");
  EXPECT_FALSE(forearm.Has("lower"));
  const auto& finger = m.nodes[*robot->FindLink("r_gripper_r_finger_link")].extras.Get("joint");
  EXPECT_EQ(finger.Get("mimic").Get("joint").Get<std::string>(), "r_gripper_l_finger_joint");
  EXPECT_GE(m.images.size(), 10u) << "the PR2's Collada textures are embedded";
}

TEST(GltfExportTest, NegativeScaleMirrorsWithCorrectWinding) {
  // A box mesh file mirrored by scale="-1 1 1": triangles must still face outwards.
  const fs::path dir = deimos::testing::TempDir("mirror");
  {
    std::ofstream stl(dir / "box.stl");
    stl << "solid box\n";
    const ImportedMesh box = Tessellate([] {
      model::Geometry g;
      g.box_size = Eigen::Vector3d(0.2, 0.1, 0.05);
      return g;
    }());
    for (size_t t = 0; t < box.indices.size(); t += 3) {
      const Eigen::Vector3f& a = box.positions[box.indices[t]];
      const Eigen::Vector3f& b = box.positions[box.indices[t + 1]];
      const Eigen::Vector3f& c = box.positions[box.indices[t + 2]];
      const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
      stl << "facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n outer loop\n";
      for (const auto* p : {&a, &b, &c}) stl << "  vertex " << (*p + Eigen::Vector3f(1, 0, 0)).transpose() << "\n";
      stl << " endloop\nendfacet\n";
    }
    stl << "endsolid box\n";
  }
  std::ofstream(dir / "r.urdf") << "<robot name=\"m\"><link name=\"a\"><visual><geometry><mesh filename=\"box.stl\" "
                                   "scale=\"-1 1 1\"/></geometry></visual></link></robot>";
  auto robot = Load(dir / "r.urdf");
  Diagnostics d;
  auto glb = ExportGlb(*robot, {}, d);
  ASSERT_TRUE(glb.ok());
  const tinygltf::Model m = ReadBack(*glb);
  const auto& prim = m.meshes[0].primitives[0];
  const float* pos = AccessorData(m, prim.attributes.at("POSITION"));
  const auto& ia = m.accessors[prim.indices];
  const auto* idx = reinterpret_cast<const std::uint32_t*>(AccessorData(m, prim.indices));
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  const size_t nv = m.accessors[prim.attributes.at("POSITION")].count;
  for (size_t v = 0; v < nv; ++v) centre += Eigen::Vector3f(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]);
  centre /= static_cast<float>(nv);
  EXPECT_NEAR(centre.x(), -1.0f, 1e-5) << "mirrored to x = -1";
  for (size_t t = 0; t < ia.count; t += 3) {
    Eigen::Vector3f p[3];
    for (int k = 0; k < 3; ++k) p[k] = Eigen::Vector3f(pos[3 * idx[t + k]], pos[3 * idx[t + k] + 1], pos[3 * idx[t + k] + 2]);
    const Eigen::Vector3f face = (p[1] - p[0]).cross(p[2] - p[0]);
    EXPECT_GT(face.dot((p[0] + p[1] + p[2]) / 3 - centre), 0) << "triangle " << t / 3 << " faces inwards";
  }
  const json report = Check(Write(*glb, "mirror.glb"));
  EXPECT_EQ(report["validator"]["errors"], 0) << report["validator"].dump(2);
}

TEST(TessellateTest, PrimitivesAreClosedOutwardAndUnitNormal) {
  for (auto type : {model::GeometryType::kBox, model::GeometryType::kCylinder, model::GeometryType::kSphere}) {
    model::Geometry g;
    g.type = type;
    g.box_size = Eigen::Vector3d(0.3, 0.2, 0.1);
    g.radius = 0.1;
    g.length = 0.4;
    const ImportedMesh m = Tessellate(g);
    ASSERT_EQ(m.normals.size(), m.positions.size());
    for (const auto& n : m.normals) EXPECT_NEAR(n.norm(), 1.0f, 1e-5);
    for (size_t t = 0; t < m.indices.size(); t += 3) {
      const auto& a = m.positions[m.indices[t]];
      const auto& b = m.positions[m.indices[t + 1]];
      const auto& c = m.positions[m.indices[t + 2]];
      const Eigen::Vector3f face = (b - a).cross(c - a);
      EXPECT_GE(face.dot((a + b + c) / 3), 0) << "outward";
    }
  }
}

TEST(TessellateTest, TextureCoordinatesAreMetresAlongTheSurface) {
  // A repeating texture must have the same real size on every primitive: a 2 m x 1 m x 0.5 m
  // box's top spans 2 x 1 in UV, along its longer side; a cylinder's side unrolls to its
  // circumference by its length; a sphere's latitude spans half its circumference.
  model::Geometry box;
  box.type = model::GeometryType::kBox;
  box.box_size = Eigen::Vector3d(2.0, 1.0, 0.5);
  const ImportedMesh b = Tessellate(box);
  ASSERT_EQ(b.uvs.size(), b.positions.size());
  for (size_t face = 0; face < 6; ++face) {
    Eigen::Vector2f lo(1e9f, 1e9f), hi(-1e9f, -1e9f);
    for (size_t k = 4 * face; k < 4 * face + 4; ++k) {
      lo = lo.cwiseMin(b.uvs[k]);
      hi = hi.cwiseMax(b.uvs[k]);
    }
    const Eigen::Vector3f n = b.normals[4 * face];
    const Eigen::Vector2f span = hi - lo;
    if (std::abs(n.z()) > 0.5f) {
      EXPECT_TRUE(span.isApprox(Eigen::Vector2f(2.0f, 1.0f))) << span.transpose();
    }
    if (std::abs(n.x()) > 0.5f) {
      EXPECT_TRUE(span.isApprox(Eigen::Vector2f(1.0f, 0.5f))) << span.transpose();
    }
    if (std::abs(n.y()) > 0.5f) {
      EXPECT_TRUE(span.isApprox(Eigen::Vector2f(2.0f, 0.5f))) << span.transpose();
    }
  }
  model::Geometry cylinder;
  cylinder.type = model::GeometryType::kCylinder;
  cylinder.radius = 0.1;
  cylinder.length = 0.4;
  const ImportedMesh c = Tessellate(cylinder, 32);
  ASSERT_EQ(c.uvs.size(), c.positions.size());
  float u_max = 0, v_span = 0;
  for (size_t k = 0; k < c.uvs.size(); ++k) {
    if (std::abs(c.normals[k].z()) > 0.5f) {  // a cap: the position seen from above
      EXPECT_FLOAT_EQ(c.uvs[k].x(), c.positions[k].x());
      EXPECT_FLOAT_EQ(c.uvs[k].y(), c.positions[k].y());
      continue;
    }
    u_max = std::max(u_max, c.uvs[k].x());
    v_span = std::max(v_span, 2 * std::abs(c.uvs[k].y()));
  }
  EXPECT_NEAR(u_max, 2 * std::numbers::pi * 0.1, 1e-5);
  EXPECT_NEAR(v_span, 0.4, 1e-6);
  model::Geometry sphere;
  sphere.type = model::GeometryType::kSphere;
  sphere.radius = 0.1;
  const ImportedMesh sp = Tessellate(sphere, 32);
  ASSERT_EQ(sp.uvs.size(), sp.positions.size());
  float v_max = 0;
  for (const Eigen::Vector2f& uv : sp.uvs) v_max = std::max(v_max, uv.y());
  EXPECT_NEAR(v_max, std::numbers::pi * 0.1, 1e-5);
}

TEST(GltfExportTest, TheKitchenIsTexturedAndItsTexturesAreWhatTheScriptMakes) {
  // The project's kitchen: its primitives carry the URDF materials' textures (wood, stone, tiles,
  // plaster, brushed steel), each embedded once, with texture coordinates; and the committed
  // PNGs are what scripts/make-textures writes today.
  const fs::path src = deimos::testing::SourceDir();
  auto kitchen = Load(src / "worlds/kitchen/kitchen.urdf");
  ASSERT_NE(kitchen, nullptr);
  Diagnostics d;
  GltfExportStats stats;
  auto glb = ExportGlb(*kitchen, {}, d, &stats);
  ASSERT_TRUE(glb.ok()) << glb.error().message;
  EXPECT_EQ(d.Count(Severity::kWarning), 0) << d.Format();
  EXPECT_EQ(stats.textures, 5);
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb->data()),
                                          static_cast<unsigned>(glb->size())))
      << err;
  int textured = 0, with_uvs = 0;
  for (const tinygltf::Mesh& mesh : model.meshes) {
    for (const tinygltf::Primitive& prim : mesh.primitives) {
      const bool t = model.materials[prim.material].pbrMetallicRoughness.baseColorTexture.index >= 0;
      textured += t;
      with_uvs += t && prim.attributes.count("TEXCOORD_0");
    }
  }
  EXPECT_GT(textured, 0);
  EXPECT_EQ(with_uvs, textured) << "every textured primitive has its coordinates";
  const fs::path out = deimos::testing::TempDir("textures");
  ASSERT_EQ(std::system(("python3 " + (src / "scripts/make-textures").string() + " " + out.string() + " > /dev/null").c_str()), 0);
  for (const char* name : {"wood", "stone", "tiles", "plaster", "brushed"}) {
    auto read = [](const fs::path& p) {
      std::ifstream in(p, std::ios::binary);
      return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    };
    const std::string committed = read(src / "worlds/kitchen/textures" / (std::string(name) + ".png"));
    EXPECT_FALSE(committed.empty()) << name;
    EXPECT_TRUE(committed == read(out / (std::string(name) + ".png"))) << name << ".png: run scripts/make-textures";
  }
}

}  // namespace
}  // namespace deimos::rig
