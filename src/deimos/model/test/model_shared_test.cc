// Every real robot in ../shared loads without a manual edit, with exactly the findings it has.
#include <gtest/gtest.h>

#include <map>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/model/topology.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::model {
namespace {

namespace fs = std::filesystem;

struct Expected {
  const char* name;
  int links, joints, dofs, mimics, continuous;
  std::vector<std::pair<std::string, std::string>> chains;
  // Substrings of the warnings the file really deserves, each matched by exactly one warning.
  std::vector<std::string> warnings;
};

const std::map<std::string, Expected>& Table() {
  static const std::map<std::string, Expected> table{
      {"pr2",
       {"pr2", 99, 98, 39, 6, 19,
        {{"torso_lift_link", "r_wrist_roll_link"}, {"torso_lift_link", "l_wrist_roll_link"}},
        {"link 'sensor_mount_link' has an inertia that is not physically valid",
         "link 'double_stereo_link' has an inertia that is not physically valid"}}},
      {"panda", {"panda", 13, 12, 8, 1, 0, {{"panda_link0", "panda_link7"}}, {}}},
      {"ur5", {"ur5", 11, 10, 6, 0, 0, {{"world", "wrist_3_link"}}, {}}},
      {"baxter",
       {"baxter", 57, 56, 17, 2, 0,
        {{"torso", "right_wrist"}, {"torso", "left_wrist"}},
        {"PEDESTAL.DAE' not found", "link 'left_gripper' has an inertia that is not physically valid",
         "link 'right_gripper' has an inertia that is not physically valid"}}},
      {"kinova", {"kinova", 13, 12, 6, 0, 3, {{"base", "j2s6s200_link_6"}}, {}}},
      {"tiago_dual",
       {"tiago_dual", 130, 129, 101, 0, 10,
        {{"torso_lift_link", "arm_left_7_link"}, {"torso_lift_link", "arm_right_7_link"}},
        {"'base_antenna_left_link' has an inertia", "'base_antenna_right_link' has an inertia",
         "'arm_left_1_link' has an inertia", "'arm_right_1_link' has an inertia", "'arm_left_tool_link' has an inertia",
         "'arm_right_tool_link' has an inertia", "'wrist_left_ft_link' has an inertia",
         "'wrist_right_ft_link' has an inertia", "'wrist_left_ft_tool_link' has an inertia",
         "'wrist_right_ft_tool_link' has an inertia"}}},
      {"iai_kitchen", {"iai_oven_area", 60, 59, 23, 0, 0, {}, {}}},
  };
  return table;
}

class SharedRobotTest : public ::testing::TestWithParam<testing::SharedRobot> {};

TEST_P(SharedRobotTest, LoadsWithExactlyTheExpectedFindings) {
  const fs::path shared = deimos::testing::SharedDir();
  const Expected& e = Table().at(GetParam().name);
  UrdfLoadOptions options;
  options.package_path = {shared / "robots", shared / "worlds"};
  Diagnostics d;
  ::testing::internal::CaptureStderr();
  auto result = LoadUrdfFile(shared / GetParam().path, options, d);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  ASSERT_TRUE(result.ok()) << d.Format();
  const RobotModel& m = **result;
  EXPECT_EQ(m.name(), e.name);
  EXPECT_EQ(m.num_links(), e.links);
  EXPECT_EQ(m.num_joints(), e.joints);
  EXPECT_EQ(m.num_dofs(), e.dofs);
  int mimics = 0, continuous = 0;
  for (const Joint& j : m.joints()) {
    mimics += j.mimic.has_value();
    continuous += j.type == JointType::kContinuous;
    if (j.type == JointType::kContinuous) {
      EXPECT_FALSE(j.limits.has_position_limits) << j.name;
    }
  }
  EXPECT_EQ(mimics, e.mimics);
  EXPECT_EQ(continuous, e.continuous);

  std::vector<std::pair<std::string, std::string>> chains;
  for (const ChainSuggestion& c : SuggestArmChains(m)) chains.emplace_back(m.link(c.root_link).name, m.link(c.tip_link).name);
  EXPECT_EQ(chains, e.chains);

  EXPECT_EQ(d.Count(Severity::kError), 0);
  ASSERT_EQ(d.Count(Severity::kWarning), static_cast<int>(e.warnings.size())) << d.Format();
  for (const std::string& w : e.warnings) {
    int matches = 0;
    for (const Diagnostic& diag : d.entries()) matches += diag.message.find(w) != std::string::npos;
    EXPECT_EQ(matches, 1) << "warning containing \"" << w << "\"\n" << d.Format();
  }
  // No mesh is left unresolved except Baxter's known missing pedestal.
  int missing = 0;
  for (const Link& l : m.links()) {
    for (const Visual& v : l.visuals) missing += v.geometry.missing;
    for (const Collision& c : l.collisions) missing += c.geometry.missing;
  }
  EXPECT_EQ(missing, GetParam().name == std::string("baxter") ? 1 : 0);
}

INSTANTIATE_TEST_SUITE_P(Shared, SharedRobotTest, ::testing::ValuesIn(testing::kSharedRobots),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(SharedRobotTest, BaxterPedestalWarningIsClear) {
  const fs::path shared = deimos::testing::SharedDir();
  UrdfLoadOptions options;
  options.package_path = {shared / "robots"};
  Diagnostics d;
  const fs::path urdf = shared / "robots/example-robot-data/robots/baxter_description/urdf/baxter.urdf";
  ASSERT_TRUE(LoadUrdfFile(urdf, options, d).ok());
  std::vector<std::string> pedestal;
  for (const Diagnostic& diag : d.entries()) {
    if (diag.message.find("PEDESTAL") != std::string::npos) pedestal.push_back(diag.message);
  }
  ASSERT_EQ(pedestal.size(), 1u) << d.Format();
  EXPECT_EQ(pedestal[0], urdf.string() +
                             ":985: link 'pedestal': "
                             "'package://example-robot-data/robots/baxter_description/meshes/base/PEDESTAL.DAE' not "
                             "found: no file " +
                             (shared / "robots/example-robot-data/robots/baxter_description/meshes/base/PEDESTAL.DAE")
                                 .string() +
                             "; the link keeps its frame, this geometry is left out");
}

TEST(SharedRobotTest, Pr2KnownDefectsAreHandled) {
  const fs::path shared = deimos::testing::SharedDir();
  UrdfLoadOptions options;
  options.package_path = {shared / "robots"};
  Diagnostics d;
  auto r = LoadUrdfFile(shared / testing::kSharedRobots[0].path, options, d);
  ASSERT_TRUE(r.ok()) << d.Format();
  const RobotModel& m = **r;
  // The millimetre-scale, upper-case .STL of the head mount resolves and keeps its scale.
  const Link& mount = m.link(*m.FindLink("head_mount_link"));
  ASSERT_EQ(mount.visuals.size(), 1u);
  EXPECT_EQ(mount.visuals[0].geometry.mesh_path.extension(), ".STL");
  EXPECT_FALSE(mount.visuals[0].geometry.missing);
  EXPECT_TRUE(mount.visuals[0].geometry.mesh_scale.isApprox(Eigen::Vector3d::Constant(0.001)));
  // Textures of the caster/wheel materials resolve.
  int textures = 0;
  for (const Link& l : m.links()) {
    for (const Visual& v : l.visuals) textures += v.material && !v.material->texture_path.empty();
  }
  EXPECT_GT(textures, 0);
}

}  // namespace
}  // namespace deimos::model
