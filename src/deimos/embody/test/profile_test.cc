// Profiles: the shipped ones load, their errors name the field; the profiles deimos proposes
// from a URDF match the hand-written ones (PR2, TIAGo dual) and drive a body on every shared
// robot with an arm.
#include <gtest/gtest.h>

#include <string>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/profile_guess.h"
#include "deimos/embody/test/bodies.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::embody {
namespace {

using namespace deimos::embody::testing;

std::string ProfileError(const std::string& json) {
  auto robot = Robot(kBodies[0]);
  auto p = ParseProfile(json, "pr2.json", *robot);
  EXPECT_FALSE(p.ok());
  return p.ok() ? "" : p.error().message;
}

TEST(ProfileTest, ShippedProfilesLoad) {
  for (const Body& b : kBodies) {
    auto robot = Robot(b);
    auto p = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->robot, robot->name());
    EXPECT_EQ(p->arms.size(), 2u);
    EXPECT_GE(p->footprint.size(), 4u);
  }
  // The full PR2 from ../shared has the same names: the same profile serves it.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto full = model::LoadUrdfFile(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path, options, d);
  ASSERT_TRUE(full.ok());
  auto p = LoadProfile(deimos::testing::SourceDir() / "profiles/pr2.json", **full);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_TRUE(BodyMapping::Create(*full, *p).ok());
}

// `deimos profile`: on the PR2 and TIAGo dual the proposal makes the hand-written profiles'
// choices: the arms (side, root, tip), their grippers (joints, which limit is open), the head
// (pan, tilt, camera) and the torso.
TEST(ProposedProfileTest, OnThePr2AndTiagoItChoosesWhatTheWrittenProfilesDo) {
  for (const Body& b : kBodies) {
    SCOPED_TRACE(b.name);
    auto robot = Robot(b);
    auto proposed = ProposeProfile(*robot);
    ASSERT_TRUE(proposed.ok()) << proposed.error().message;
    auto guess = ParseProfile(proposed->json, "proposed.json", *robot);
    ASSERT_TRUE(guess.ok()) << guess.error().message;
    auto written = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
    ASSERT_TRUE(written.ok()) << written.error().message;
    EXPECT_EQ(guess->torso_dof, written->torso_dof);
    EXPECT_EQ(guess->head_pan_dof, written->head_pan_dof);
    EXPECT_EQ(guess->head_tilt_dof, written->head_tilt_dof);
    EXPECT_EQ(robot->link(guess->eye_link).name, robot->link(written->eye_link).name);
    std::vector<std::string> ge = guess->envelopes, we = written->envelopes;
    std::sort(ge.begin(), ge.end());
    std::sort(we.begin(), we.end());
    EXPECT_EQ(ge, we);
    EXPECT_EQ(guess->footprint.empty(), written->footprint.empty()) << "a mobile base";
    ASSERT_EQ(guess->arms.size(), written->arms.size()) << proposed->json;
    for (size_t a = 0; a < written->arms.size(); ++a) {
      const ArmProfile& g = guess->arms[a];
      const ArmProfile& w = written->arms[a];
      EXPECT_EQ(g.name, w.name);
      EXPECT_EQ(g.hand, w.hand);
      EXPECT_EQ(g.root, w.root);
      EXPECT_EQ(g.tip, w.tip);
      std::vector<int> gd = g.gripper.dofs, wd = w.gripper.dofs;
      std::sort(gd.begin(), gd.end());
      std::sort(wd.begin(), wd.end());
      EXPECT_EQ(gd, wd) << proposed->json;
      EXPECT_EQ(g.gripper.open.size(), w.gripper.open.size());
      for (size_t k = 0; k < g.gripper.dofs.size() && k < w.gripper.dofs.size(); ++k) {
        const size_t in_w = std::find(w.gripper.dofs.begin(), w.gripper.dofs.end(), g.gripper.dofs[k]) - w.gripper.dofs.begin();
        if (in_w < w.gripper.dofs.size()) {
          EXPECT_EQ(g.gripper.open[k], w.gripper.open[in_w]) << robot->dofs()[g.gripper.dofs[k]].name;
        }
      }
    }
    // It says what it found and how sure it is.
    ASSERT_FALSE(proposed->findings.empty());
    for (const ProfileFinding& f : proposed->findings) {
      EXPECT_TRUE(f.confidence == "sure" || f.confidence == "likely" || f.confidence == "guess") << f.part;
      EXPECT_FALSE(f.why.empty()) << f.part;
    }
  }
}

// On robots without a written profile it gives one that loads and drives a body: Fetch (one arm
// on a mobile base, a torso lift, a pan/tilt head, two finger joints), Panda, UR5, Kinova (no
// gripper joints: its fingers are fixed) and Baxter (two arms on a fixed base, a pan head).
TEST(ProposedProfileTest, OtherRobotsGetAProfileThatDrivesABody) {
  struct Case {
    const char* path;
    size_t arms;
    bool torso, head, gripper, mobile;
  };
  const Case cases[] = {
      {"robots/fetch_description/robots/fetch.urdf", 1, true, true, true, true},
      {deimos::testing::kSharedRobots[1].path, 1, false, false, true, false},  // Panda
      {deimos::testing::kSharedRobots[2].path, 1, false, false, false, false},  // UR5
      {deimos::testing::kSharedRobots[4].path, 1, false, false, false, false},  // Kinova
      {deimos::testing::kSharedRobots[3].path, 2, false, true, true, false},  // Baxter (one finger joint each)
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto robot = model::LoadUrdfFile(deimos::testing::SharedDir() / c.path, options, d);
    ASSERT_TRUE(robot.ok()) << robot.error().message;
    auto proposed = ProposeProfile(**robot);
    ASSERT_TRUE(proposed.ok()) << proposed.error().message;
    auto p = ParseProfile(proposed->json, "proposed.json", **robot);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->arms.size(), c.arms) << proposed->json;
    EXPECT_EQ(p->torso_dof >= 0, c.torso) << proposed->json;
    EXPECT_EQ(p->head_pan_dof >= 0, c.head) << proposed->json;
    EXPECT_EQ(!p->footprint.empty(), c.mobile) << proposed->json;
    for (const ArmProfile& arm : p->arms) EXPECT_EQ(!arm.gripper.dofs.empty(), c.gripper) << proposed->json;
    auto mapping = BodyMapping::Create(*robot, *p);
    ASSERT_TRUE(mapping.ok()) << mapping.error().message;
  }
  // Fetch's arm: from its torso lift to the wrist roll, seven joints; the two fingers open at
  // their upper limits; the head camera's colour frame is the eye.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto fetch = model::LoadUrdfFile(deimos::testing::SharedDir() / cases[0].path, options, d);
  ASSERT_TRUE(fetch.ok());
  auto p = ParseProfile(ProposeProfile(**fetch)->json, "fetch.json", **fetch);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->arms[0].root, "torso_lift_link");
  EXPECT_EQ(p->arms[0].tip, "wrist_roll_link");
  EXPECT_EQ(p->arms[0].gripper.dofs.size(), 2u);
  EXPECT_EQ(p->arms[0].gripper.open[0], (*fetch)->dofs()[p->arms[0].gripper.dofs[0]].upper);
  EXPECT_EQ((*fetch)->link(p->eye_link).name, "head_camera_rgb_frame");
  EXPECT_EQ((*fetch)->dofs()[p->torso_dof].name, "torso_lift_joint");
  // The tool centres, where no frame names one: between the fingertips. Fetch's fingers are
  // their own tips, and slide from gripper_link; Baxter's tips are fixed 11 cm out on its
  // fingers, where Rethink's own endpoint frames (right_gripper, left_gripper) are.
  const auto tool_from = [](const model::RobotModel& robot, const ArmProfile& arm, const char* frame) {
    kinematics::KinematicsData fk(robot);
    kinematics::ForwardKinematics(robot, fk, robot.ZeroConfiguration());
    const RigidTransform X_WC = fk.X_WL(*robot.FindLink(arm.tip)) * arm.X_TC;
    return (X_WC.translation() - fk.X_WL(*robot.FindLink(frame)).translation()).norm();
  };
  EXPECT_LT(tool_from(**fetch, p->arms[0], "gripper_link"), 0.005);
  auto baxter = model::LoadUrdfFile(deimos::testing::SharedDir() / cases[4].path, options, d);
  ASSERT_TRUE(baxter.ok());
  auto b = ParseProfile(ProposeProfile(**baxter)->json, "baxter.json", **baxter);
  ASSERT_TRUE(b.ok());
  for (const ArmProfile& arm : b->arms) {
    EXPECT_LT(tool_from(**baxter, arm, arm.name == "right" ? "right_gripper" : "left_gripper"), 0.005) << arm.name;
    ASSERT_EQ(arm.gripper.dofs.size(), 1u);
    EXPECT_EQ(arm.gripper.open[0], (*baxter)->dofs()[arm.gripper.dofs[0]].upper) << "the fingers apart at the upper limit";
  }
}

// A robot without an arm: a clear message, no profile.
TEST(ProposedProfileTest, ARobotWithoutAnArmIsAClearError) {
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto kitchen = model::LoadUrdfFile(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.urdf", options, d);
  ASSERT_TRUE(kitchen.ok());
  auto proposed = ProposeProfile(**kitchen);
  ASSERT_FALSE(proposed.ok());
  EXPECT_EQ(proposed.error().message,
            "robot 'deimos_kitchen' has no arm: no serial chain of 4 or more revolute joints (it has no revolute joint outside a hand); "
            "write a profile by hand (docs/profiles.md)");
}

TEST(ProfileTest, ErrorsNameTheField) {
  const std::string head = R"("head": {"eye_link": "head_mount_kinect_rgb_link"})";
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {"joint": "spine"}})"),
            "pr2.json: torso.joint: robot 'pr2' has no joint 'spine'");
  EXPECT_EQ(ProfileError(R"({"head": {"eye_link": "eye"}})"), "pr2.json: head.eye_link: robot 'pr2' has no link 'eye'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist"}]})"),
            "pr2.json: arms[0].tip: robot 'pr2' has no link 'r_wrist'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "r_wrist_roll_link", "tip": "torso_lift_link"}]})"),
            "pr2.json: arms[0].tip: link 'torso_lift_link' is not below 'r_wrist_roll_link'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "middle", "root": "a", "tip": "b"}]})"),
            "pr2.json: arms[0].hand: expected \"left\" or \"right\", not \"middle\"");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist_roll_link", "rest": {"r_elbow_flex_joint": 1.0}}]})"),
            "pr2.json: arms[0].rest.r_elbow_flex_joint: 1 is outside the limits [-2.3213, 0]");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {"joint": "r_gripper_r_finger_joint"}})"),
            "pr2.json: torso.joint: joint 'r_gripper_r_finger_joint' is not a degree of freedom (fixed or mimic)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"torso_speed": 1}})"), "pr2.json: comfort.torso_speed: unknown setting");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"scale_from": 1.2}})"),
            "pr2.json: comfort.scale_from: must be below 1 (a share of the person's arm length)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"follow_position": -0.1}})"),
            "pr2.json: comfort.follow_position: must not be negative");
  EXPECT_EQ(ProfileError("{" + head + R"(, "legs": 2})"), "pr2.json: legs: unknown field (known: robot, base, torso, head, arms, envelopes, comfort)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "envelopes": "base_link"})"), "pr2.json: envelopes: expected an array of link names");
  EXPECT_EQ(ProfileError("{" + head + R"(, "envelopes": ["base_link", "safety_box"]})"),
            "pr2.json: envelopes[1]: robot 'pr2' has no link 'safety_box'");
  EXPECT_EQ(ProfileError(R"({"torso": {"joint": "torso_lift_joint"}})"), "pr2.json: head: missing (at least head.eye_link)");
  EXPECT_EQ(ProfileError("{\"head\": ").rfind("pr2.json: not valid JSON: ", 0), 0u);
  // Found by the fuzzer (fuzz_profile): a number too large for a double used to terminate.
  EXPECT_EQ(ProfileError(R"({"head": 55E555})").rfind("pr2.json: not valid JSON: ", 0), 0u);
  // Found by the fuzzer in CI: a mistyped gripper end, and sections that are not objects, used to
  // throw out of the parser (nlohmann's type_error) and terminate the program.
  const std::string arm = R"("name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist_roll_link")";
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "gripper": {"open": 1, "joints": ["r_gripper_l_finger_joint"]}}]})"),
            "pr2.json: arms[0].gripper.open: expected \"upper\" or \"lower\"");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "gripper": []}]})"), "pr2.json: arms[0].gripper: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "tool_offset": 3}]})"), "pr2.json: arms[0].tool_offset: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [7]})"), "pr2.json: arms[0]: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r"}]})"), "pr2.json: arms[0].hand: missing (\"left\" or \"right\")");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": "torso_lift_joint"})"), "pr2.json: torso: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {}})"), "pr2.json: torso.joint: expected a string");
  EXPECT_EQ(ProfileError("{" + head + R"(, "base": [1]})"), "pr2.json: base: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": 1})"), "pr2.json: comfort: expected an object");
  EXPECT_EQ(ProfileError(R"({"head": null})"), "pr2.json: head: expected an object");
  EXPECT_NE(ProfileError(R"({"robot": "pr2", "base": {"mode": "fly"}})").find("base.mode: expected \"follow_headset\" or \"locomotion\""),
            std::string::npos);
}

}  // namespace
}  // namespace deimos::embody
