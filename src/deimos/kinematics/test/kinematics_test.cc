// Forward kinematics: cross-checked against KDL on every shared robot, the project's PR2
// against the full PR2, and hand-derived poses.
#include <gtest/gtest.h>

#include <kdl/treefksolverpos_recursive.hpp>
#include <numbers>
#include <random>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/common/testing_alloc.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/kinematics/kdl_tree.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::kinematics {
namespace {

namespace fs = std::filesystem;
using model::RobotModel;

std::shared_ptr<const RobotModel> LoadShared(const fs::path& path) {
  const fs::path shared = deimos::testing::SharedDir();
  model::UrdfLoadOptions options;
  options.package_path = {shared / "robots", shared / "worlds"};
  Diagnostics d;
  auto r = model::LoadUrdfFile(path.is_absolute() ? path : shared / path, options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return r.ok() ? *r : nullptr;
}

// Seeded random configurations; continuous joints range over [-3 pi, 3 pi] to cover wrapping.
std::vector<double> RandomQ(const RobotModel& m, std::mt19937_64& rng) {
  std::vector<double> q(m.num_dofs());
  for (int i = 0; i < m.num_dofs(); ++i) {
    const model::Dof& d = m.dofs()[i];
    const double lo = d.bounded ? d.lower : -3 * std::numbers::pi;
    const double hi = d.bounded ? d.upper : 3 * std::numbers::pi;
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

class KdlCrossCheck : public ::testing::TestWithParam<deimos::testing::SharedRobot> {};

TEST_P(KdlCrossCheck, EveryLinkPoseMatchesKdlTo1e12) {
  auto robot = LoadShared(GetParam().path);
  ASSERT_NE(robot, nullptr);
  auto tree = ToKdlTree(*robot);
  ASSERT_TRUE(tree.ok()) << tree.error().message;
  ASSERT_EQ(static_cast<int>(tree->getNrOfSegments()), robot->num_links() - 1);
  KDL::TreeFkSolverPos_recursive kdl(*tree);
  KinematicsData data(*robot);
  std::mt19937_64 rng(42);
  double worst = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const std::vector<double> q = RandomQ(*robot, rng);
    ForwardKinematics(*robot, data, q);
    KDL::JntArray kq(tree->getNrOfJoints());
    for (const auto& [name, element] : tree->getSegments()) {
      const KDL::Joint& kj = GetTreeElementSegment(element).getJoint();
      if (kj.getType() == KDL::Joint::None) continue;
      kq(GetTreeElementQNr(element)) = data.joint_positions()[*robot->FindJoint(kj.getName())];
    }
    for (int l = 1; l < robot->num_links(); ++l) {
      KDL::Frame F;
      ASSERT_GE(kdl.JntToCart(kq, F, robot->link(l).name), 0);
      const double diff = MaxAbsDifference(FromKdl(F), data.X_WL(l));
      worst = std::max(worst, diff);
      ASSERT_LT(diff, 1e-12) << robot->link(l).name << " trial " << trial;
    }
  }
  RecordProperty("worst_difference", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Shared, KdlCrossCheck, ::testing::ValuesIn(deimos::testing::kSharedRobots),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(ForwardKinematicsTest, HandDerivedPoses) {
  // PR2 at zero: base_footprint_joint z 0.051 + torso_lift_joint (-0.05, 0, 0.739675); the right
  // arm is 0.1 (shoulder to upper arm) + 0.4 (upper arm) + 0.321 (forearm) along x at y -0.188.
  auto pr2 = LoadShared(deimos::testing::kSharedRobots[0].path);
  ASSERT_NE(pr2, nullptr);
  KinematicsData data(*pr2);
  std::vector<double> q(pr2->num_dofs(), 0.0);
  ForwardKinematics(*pr2, data, q);
  EXPECT_TRUE(data.X_WL(*pr2->FindLink("torso_lift_link")).translation().isApprox(Eigen::Vector3d(-0.05, 0, 0.790675), 1e-12));
  EXPECT_TRUE(data.X_WL(*pr2->FindLink("r_wrist_roll_link")).translation().isApprox(Eigen::Vector3d(0.771, -0.188, 0.790675), 1e-12));
  // Raising the torso by 0.2 m lifts the wrist by exactly that.
  q[*pr2->FindDof("torso_lift_joint")] = 0.2;
  ForwardKinematics(*pr2, data, q);
  EXPECT_NEAR(data.X_WL(*pr2->FindLink("r_wrist_roll_link")).translation().z(), 0.990675, 1e-12);

  // Panda at q = 0: flange (link8) at (0.088, 0, 0.926), link7 0.107 above it, pointing down.
  auto panda = LoadShared(deimos::testing::kSharedRobots[1].path);
  ASSERT_NE(panda, nullptr);
  KinematicsData pd(*panda);
  ForwardKinematics(*panda, pd, std::vector<double>(panda->num_dofs(), 0.0));
  EXPECT_TRUE(pd.X_WL(*panda->FindLink("panda_link8")).translation().isApprox(Eigen::Vector3d(0.088, 0, 0.926), 1e-12));
  EXPECT_TRUE(pd.X_WL(*panda->FindLink("panda_link7")).translation().isApprox(Eigen::Vector3d(0.088, 0, 1.033), 1e-12));
  EXPECT_NEAR((pd.X_WL(*panda->FindLink("panda_link8")).linear() * Eigen::Vector3d::UnitZ()).z(), -1.0, 1e-12);
}

TEST(ForwardKinematicsTest, DoesNotAllocate) {
  auto tiago = LoadShared(deimos::testing::kSharedRobots[5].path);
  ASSERT_NE(tiago, nullptr);
  KinematicsData data(*tiago);
  std::mt19937_64 rng(5);
  const std::vector<double> q = RandomQ(*tiago, rng);
  const RigidTransform X_WR = MakeTransformRpy({1, 0, 0}, {0, 0, 0.5});
  const std::size_t before = deimos::testing::AllocationCount();
  for (int i = 0; i < 100; ++i) ForwardKinematics(*tiago, data, q, X_WR);
  EXPECT_EQ(deimos::testing::AllocationCount(), before);
  // The counter itself works: a vector allocates.
  std::vector<double> v(10);
  EXPECT_GT(deimos::testing::AllocationCount(), before);
}

TEST(ForwardKinematicsTest, MimicJointsFollowTheirLeader) {
  auto pr2 = LoadShared(deimos::testing::kSharedRobots[0].path);
  ASSERT_NE(pr2, nullptr);
  KinematicsData data(*pr2);
  std::vector<double> q(pr2->num_dofs(), 0.0);
  q[*pr2->FindDof("r_gripper_l_finger_joint")] = 0.3;
  ForwardKinematics(*pr2, data, q);
  const int follower = *pr2->FindJoint("r_gripper_r_finger_joint");
  const model::Mimic& m = *pr2->joint(follower).mimic;
  EXPECT_EQ(pr2->joint(m.leader).name, "r_gripper_l_finger_joint");
  EXPECT_DOUBLE_EQ(data.joint_positions()[follower], m.multiplier * 0.3 + m.offset);
}

TEST(ForwardKinematicsTest, RootPoseAndMisuse) {
  auto ur5 = LoadShared(deimos::testing::kSharedRobots[2].path);
  ASSERT_NE(ur5, nullptr);
  KinematicsData data(*ur5);
  std::vector<double> q(ur5->num_dofs(), 0.4);
  ForwardKinematics(*ur5, data, q);
  const RigidTransform tip = data.X_WL(ur5->num_links() - 1);
  const RigidTransform X_WR = MakeTransformRpy({1, 2, 3}, {0, 0, 1});
  ForwardKinematics(*ur5, data, q, X_WR);
  EXPECT_LT(MaxAbsDifference(data.X_WL(ur5->num_links() - 1), X_WR * tip), 1e-14);

  try {
    ForwardKinematics(*ur5, data, std::vector<double>(5, 0.0));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "ForwardKinematics(): q has size 5, expected 6 (the DOFs of 'ur5')");
  }
  auto panda = LoadShared(deimos::testing::kSharedRobots[1].path);
  KinematicsData other(*panda);
  EXPECT_THROW(ForwardKinematics(*ur5, other, q), std::invalid_argument);
}

TEST(ForwardKinematicsTest, ProjectPr2HasTheFullPr2sKinematics) {
  const fs::path own = deimos::testing::SourceDir() / "robots/pr2/pr2.urdf";
  model::UrdfLoadOptions options;  // no package path: the project's PR2 needs none
  Diagnostics d;
  auto simple = model::LoadUrdfFile(own, options, d);
  ASSERT_TRUE(simple.ok()) << d.Format();
  for (const Diagnostic& diag : d.entries()) {
    EXPECT_EQ(diag.message.find("not found"), std::string::npos) << "the project's PR2 must not need ../shared";
  }
  auto full = LoadShared(deimos::testing::kSharedRobots[0].path);
  ASSERT_NE(full, nullptr);
  const RobotModel& a = **simple;
  const RobotModel& b = *full;
  ASSERT_EQ(a.num_links(), b.num_links());
  ASSERT_EQ(a.num_dofs(), b.num_dofs());
  for (int i = 0; i < a.num_dofs(); ++i) {
    EXPECT_EQ(a.dofs()[i].name, b.dofs()[i].name);
    EXPECT_EQ(a.dofs()[i].lower, b.dofs()[i].lower);
    EXPECT_EQ(a.dofs()[i].upper, b.dofs()[i].upper);
  }
  for (const model::Link& link : a.links()) {
    EXPECT_FALSE(link.visuals.empty() && !b.link(*b.FindLink(link.name)).visuals.empty()) << link.name;
    // It collides as primitives; it looks like the real one (decimated meshes of its own, beside it).
    for (const model::Collision& c : link.collisions) EXPECT_NE(c.geometry.type, model::GeometryType::kMesh) << link.name;
    for (const model::Visual& v : link.visuals) {
      if (v.geometry.type != model::GeometryType::kMesh) continue;
      EXPECT_EQ(v.geometry.mesh_path.parent_path().filename(), "meshes") << link.name;
      EXPECT_TRUE(std::filesystem::is_regular_file(v.geometry.mesh_path)) << v.geometry.mesh_path;
    }
  }
  KinematicsData da(a), db(b);
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const std::vector<double> q = RandomQ(a, rng);
    ForwardKinematics(a, da, q);
    ForwardKinematics(b, db, q);
    for (const model::Link& link : a.links()) {
      const int la = *a.FindLink(link.name);
      ASSERT_EQ(MaxAbsDifference(da.X_WL(la), db.X_WL(*b.FindLink(link.name))), 0.0) << link.name;
    }
  }
}

}  // namespace
}  // namespace deimos::kinematics
