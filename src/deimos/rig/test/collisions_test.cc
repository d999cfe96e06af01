// Collision geometry derived from visual meshes: one primitive per connected part.
#include <gtest/gtest.h>

#include <fstream>

#include "deimos/common/testing.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/rig/collisions.h"

namespace deimos::rig {
namespace {

namespace fs = std::filesystem;

// An OBJ cube of edge `s` centred at (x, y, z), as 12 triangles on 8 shared vertices.
void Cube(std::ostream& out, int& base, double x, double y, double z, double s) {
  for (int k = 0; k < 8; ++k) {
    out << "v " << x + (k & 1 ? s : -s) / 2 << " " << y + (k & 2 ? s : -s) / 2 << " " << z + (k & 4 ? s : -s) / 2 << "\n";
  }
  const int faces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
                            {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  for (const auto& f : faces) out << "f " << base + f[0] + 1 << " " << base + f[1] + 1 << " " << base + f[2] + 1 << "\n";
  base += 8;
}

std::shared_ptr<const model::RobotModel> Load(const fs::path& urdf) {
  Diagnostics d;
  auto m = model::LoadUrdfFile(urdf, {}, d);
  EXPECT_TRUE(m.ok()) << d.Format();
  return *m;
}

class CollisionsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = deimos::testing::TempDir("collisions");
    std::ofstream obj(dir_ / "shelf.obj");
    int base = 0;
    Cube(obj, base, 0, 0, 0, 0.2);      // a 20 cm block
    Cube(obj, base, 1, 0, 0, 0.1);      // a 10 cm block, 1 m away
    Cube(obj, base, 0, 1, 0, 0.002);    // a 2 mm speck
    // A flat panel: two triangles, no thickness.
    obj << "v 0 -1 0\nv 0.5 -1 0\nv 0.5 -0.5 0\nv 0 -0.5 0\n";
    obj << "f " << base + 1 << " " << base + 2 << " " << base + 3 << "\nf " << base + 1 << " " << base + 3 << " " << base + 4 << "\n";
    obj.close();
    std::ofstream(dir_ / "shelf.urdf") << R"(<?xml version="1.0"?>
<robot name="shelf">
  <link name="body"><visual><origin xyz="0 0 1"/><geometry><mesh filename="shelf.obj"/></geometry></visual></link>
  <joint name="j" type="fixed"><parent link="body"/><child link="knob"/></joint>
  <link name="knob"><visual><geometry><sphere radius="0.03"/></geometry></visual>
    <collision><geometry><sphere radius="0.05"/></geometry></collision></link>
</robot>
)";
  }
  fs::path dir_;
};

TEST_F(CollisionsTest, EachConnectedPartBecomesAPrimitive) {
  auto robot = Load(dir_ / "shelf.urdf");
  Diagnostics d;
  CollisionStats stats;
  auto derived = DeriveCollisions(*robot, {}, d, &stats);
  ASSERT_TRUE(derived.ok()) << derived.error().message;
  EXPECT_TRUE(d.empty()) << d.Format();
  const model::Link& body = (*derived)->link(*(*derived)->FindLink("body"));
  ASSERT_EQ(body.collisions.size(), 3u) << "two blocks and the panel; the speck is left out";
  EXPECT_EQ(stats.parts_dropped, 1);
  EXPECT_EQ(stats.meshes, 1);
  // Largest first: the 50 cm panel, the 20 cm block where it is (the visual's origin applies),
  // the 10 cm block.
  const model::Collision& big = body.collisions[1];
  EXPECT_EQ(big.geometry.type, model::GeometryType::kBox);
  EXPECT_LT((big.geometry.box_size - Eigen::Vector3d::Constant(0.2)).norm(), 1e-6);
  EXPECT_LT((big.X_LG.translation() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-6);
  const model::Collision& panel = body.collisions[0];
  EXPECT_EQ(panel.geometry.type, model::GeometryType::kBox);
  EXPECT_NEAR(panel.geometry.box_size.minCoeff(), 0.004, 1e-9) << "a flat part gets the minimum thickness";
  const model::Collision& small = body.collisions[2];
  EXPECT_LT((small.X_LG.translation() - Eigen::Vector3d(1, 0, 1)).norm(), 1e-6);
  // A link with collisions of its own keeps them.
  const model::Link& knob = (*derived)->link(*(*derived)->FindLink("knob"));
  ASSERT_EQ(knob.collisions.size(), 1u);
  EXPECT_DOUBLE_EQ(knob.collisions[0].geometry.radius, 0.05);
  // Everything else is the same model.
  EXPECT_EQ((*derived)->num_links(), robot->num_links());
  EXPECT_EQ((*derived)->joint(0).name, "j");
}

TEST_F(CollisionsTest, BeyondTheLimitPartsJoinTheNearest) {
  auto robot = Load(dir_ / "shelf.urdf");
  Diagnostics d;
  CollisionOptions options;
  options.max_parts_per_mesh = 1;
  CollisionStats stats;
  auto derived = DeriveCollisions(*robot, options, d, &stats);
  ASSERT_TRUE(derived.ok());
  const model::Link& body = (*derived)->link(0);
  ASSERT_EQ(body.collisions.size(), 1u);
  EXPECT_EQ(stats.parts_merged, 2);
  // One primitive enclosing all three parts (1.05 m wide at least).
  EXPECT_GT(body.collisions[0].geometry.box_size.maxCoeff(), 1.0);
}

TEST_F(CollisionsTest, AnUnreadableMeshIsAWarningNamingTheLink) {
  std::ofstream(dir_ / "shelf.obj") << "this is not an obj file\n";
  std::ofstream(dir_ / "broken.urdf") << R"(<?xml version="1.0"?>
<robot name="broken"><link name="body"><visual><geometry><mesh filename="nothing_here.stl"/></geometry></visual></link></robot>
)";
  std::ofstream(dir_ / "nothing_here.stl") << "solid nothing\n";  // an empty STL: no triangles
  auto robot = Load(dir_ / "broken.urdf");
  Diagnostics d;
  auto derived = DeriveCollisions(*robot, {}, d);
  ASSERT_TRUE(derived.ok());
  ASSERT_EQ(d.entries().size(), 1u) << d.Format();
  EXPECT_NE(d.Format().find("link 'body': no collision geometry from"), std::string::npos) << d.Format();
  EXPECT_TRUE((*derived)->link(0).collisions.empty());
}

}  // namespace
}  // namespace deimos::rig
