// The exported robot in Blender (headless, Debian's blender 3.4): one armature, one bone per
// link, the URDF hierarchy, every bone where our forward kinematics puts the link; FBX through
// Blender's exporter reads back with the same bones.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/common/random.h"
#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Runs a shell command; `output` gets what it printed (standard output and error).
int Shell(const std::string& command, std::string* output = nullptr) {
  const auto run = deimos::testing::RunCommand(command);
  if (output) *output = run.out + run.err;
  return run.exit_code;
}

json BlenderReport(const fs::path& file) {
  const fs::path out = file.parent_path() / (file.filename().string() + ".json");
  std::string log;
  const int rc = Shell("cd " + file.parent_path().string() + " && blender --background --factory-startup --python " +
                           (deimos::testing::SourceDir() / "src/deimos/rig/test/blender_check.py").string() + " -- " +
                           file.string() + " " + out.string(),
                       &log);
  EXPECT_EQ(rc, 0) << log;
  std::ifstream in(out);
  if (!in) {
    ADD_FAILURE() << "Blender wrote no report:\n" << log;
    return json::object();
  }
  return json::parse(in);
}

class BlenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(Shell("command -v blender"), 0) << "Blender is part of the set-up (scripts/setup installs it)";
    shared_ = deimos::testing::SharedDir();
    pr2_ = shared_ / deimos::testing::kSharedRobots[0].path;
    deimos::model::UrdfLoadOptions options;
    options.package_path = {shared_ / "robots"};
    deimos::Diagnostics d;
    auto r = deimos::model::LoadUrdfFile(pr2_, options, d);
    ASSERT_TRUE(r.ok()) << d.Format();
    robot_ = *r;
    dir_ = deimos::testing::TempDir("blender");
  }
  std::string Export(const std::string& extra, const std::string& name) {
    const fs::path out = dir_ / name;
    std::string log;
    EXPECT_EQ(Shell(std::string(DEIMOS_BINARY) + " export " + pr2_.string() + " --package-path " +
                        (shared_ / "robots").string() + " -q -o " + out.string() + " " + extra,
                    &log),
              0)
        << log;
    return out;
  }
  void ExpectBonesAtFk(const json& report, const std::vector<double>& q) {
    ASSERT_EQ(report["armatures"], 1);
    ASSERT_EQ(report["bones"].size(), static_cast<size_t>(robot_->num_links()));
    deimos::kinematics::KinematicsData fk(*robot_);
    deimos::kinematics::ForwardKinematics(*robot_, fk, q);
    for (int l = 0; l < robot_->num_links(); ++l) {
      const auto& link = robot_->link(l);
      const json& bone = report["bones"][link.name];
      ASSERT_TRUE(bone.is_object()) << link.name;
      if (link.parent_link < 0) {
        EXPECT_TRUE(bone["parent"].is_null());
      } else {
        EXPECT_EQ(bone["parent"], robot_->link(link.parent_link).name);
      }
      for (const char* which : {"rest_head", "pose_head"}) {
        const Eigen::Vector3d p(bone[which][0].get<double>(), bone[which][1].get<double>(), bone[which][2].get<double>());
        EXPECT_LT((p - fk.X_WL(l).translation()).norm(), 1e-5) << link.name << " " << which;
      }
    }
  }
  fs::path shared_, pr2_, dir_;
  std::shared_ptr<const deimos::model::RobotModel> robot_;
};

TEST_F(BlenderTest, ImportsThePr2AtTheZeroPose) {
  ExpectBonesAtFk(BlenderReport(Export("", "pr2.glb")), robot_->ZeroConfiguration());
}

TEST_F(BlenderTest, ImportsThePr2AtARandomPose) {
  deimos::SplitMix64 rng(99);
  std::vector<double> q(robot_->num_dofs());
  std::string args;
  for (int i = 0; i < robot_->num_dofs(); ++i) {
    const auto& d = robot_->dofs()[i];
    q[i] = d.bounded ? rng.Uniform(d.lower, d.upper) : rng.Uniform(-3, 3);
    std::ostringstream s;
    s.precision(17);
    s << " --pose " << d.name << "=" << q[i];
    args += s.str();
  }
  ExpectBonesAtFk(BlenderReport(Export(args, "pr2_posed.glb")), q);
}

TEST_F(BlenderTest, FbxThroughBlenderReadsBackWithTheSameBones) {
  const fs::path fbx = Export("--format fbx", "pr2.fbx");
  ASSERT_TRUE(fs::exists(fbx));
  const json report = BlenderReport(fbx);
  EXPECT_EQ(report["armatures"], 1);
  EXPECT_EQ(report["bones"].size(), static_cast<size_t>(robot_->num_links()));
  EXPECT_TRUE(report["bones"].contains("r_gripper_l_finger_tip_link"));
}

TEST_F(BlenderTest, FbxWithoutBlenderSaysWhatToInstall) {
  std::string log;
  const int rc = Shell("PATH=/nonexistent " + std::string(DEIMOS_BINARY) + " export " + pr2_.string() +
                           " --package-path " + (shared_ / "robots").string() + " -q --format fbx -o " +
                           (dir_ / "x.fbx").string(),
                       &log);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(log.find("--format fbx needs Blender (apt-get install blender python3-numpy)"), std::string::npos) << log;
}

}  // namespace
