// Loading URDF: one small file per kind of bad input, each with its exact message pinned.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "deimos/common/testing.h"
#include "deimos/model/resource_resolver.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::model {
namespace {

namespace fs = std::filesystem;

// Two links and a revolute joint; `joint_extra` goes inside the joint, `link_extra` inside link b.
std::string TwoLinks(const std::string& joint_extra = "", const std::string& link_extra = "",
                     const std::string& type = "revolute") {
  return "<robot name=\"r\">\n"
         "  <link name=\"a\"/>\n"
         "  <link name=\"b\">" + link_extra + "</link>\n"
         "  <joint name=\"j\" type=\"" + type + "\">\n"
         "    <parent link=\"a\"/>\n"
         "    <child link=\"b\"/>\n" + joint_extra +
         "  </joint>\n"
         "</robot>\n";
}

const char* kLimit = "    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\n";

struct Loaded {
  std::shared_ptr<const RobotModel> model;
  std::string error;
  Diagnostics diagnostics;
};

Loaded Load(const std::string& xml, UrdfLoadOptions options = {}) {
  Loaded out;
  ::testing::internal::CaptureStderr();
  auto result = LoadUrdfString(xml, "bad.urdf", options, out.diagnostics);
  const std::string stderr_text = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(stderr_text, "") << "the loader must not print; urdfdom's output is captured";
  if (result.ok()) {
    out.model = *result;
  } else {
    out.error = result.error().message;
  }
  return out;
}

// The error message of a load that must fail.
std::string ErrorOf(const std::string& xml) {
  Loaded l = Load(xml);
  EXPECT_EQ(l.model, nullptr) << "expected the load to fail";
  EXPECT_TRUE(l.diagnostics.has_errors());
  return l.error;
}

TEST(UrdfLoaderTest, LoadsAValidRobot) {
  Loaded l = Load(TwoLinks("    <axis xyz=\"0 0 2\"/>\n" + std::string(kLimit)));
  ASSERT_NE(l.model, nullptr) << l.error;
  EXPECT_TRUE(l.diagnostics.empty()) << l.diagnostics.Format();
  const RobotModel& m = *l.model;
  EXPECT_EQ(m.name(), "r");
  EXPECT_EQ(m.num_links(), 2);
  EXPECT_EQ(m.num_dofs(), 1);
  EXPECT_EQ(m.dofs()[0].name, "j");
  EXPECT_TRUE(m.dofs()[0].bounded);
  EXPECT_EQ(m.joint(0).axis, Eigen::Vector3d(0, 0, 1)) << "axes are normalised";
  EXPECT_EQ(m.joint(0).source_line, 4);
  EXPECT_EQ(m.link(1).source_line, 3);
  EXPECT_EQ(*m.FindLink("b"), 1);
  EXPECT_FALSE(m.FindLink("c").has_value());
}

TEST(UrdfLoaderTest, BrokenXml) {
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n  <link name=\"a\">\n</robot>\n"),
            "bad.urdf:2: malformed XML: this element is not closed properly (its closing tag is missing or does not "
            "match)");
  EXPECT_EQ(ErrorOf(""), "bad.urdf: the file is empty");
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n  <link name=\"a/>\n</robot>\n"),
            "bad.urdf:2: malformed XML: an attribute is malformed");
}

TEST(UrdfLoaderTest, NotARobot) {
  EXPECT_EQ(ErrorOf("<sdf version=\"1.6\"/>"), "bad.urdf:1: the root element is <sdf>, expected <robot>");
  EXPECT_EQ(ErrorOf("<robot>\n<link name=\"a\"/></robot>"), "bad.urdf:1: <robot> has no name attribute");
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n<link/></robot>"), "bad.urdf:2: <link> has no name attribute");
  EXPECT_EQ(ErrorOf("<robot name=\"r\"/>"), "bad.urdf: the robot has no links");
}

TEST(UrdfLoaderTest, MissingParentOrChildLink) {
  std::string xml = TwoLinks(kLimit);
  xml.replace(xml.find("<parent link=\"a\""), 16, "<parent link=\"x\"");
  EXPECT_EQ(ErrorOf(xml), "bad.urdf:4: joint 'j' references unknown parent link 'x'");
  xml = TwoLinks(kLimit);
  xml.replace(xml.find("<child link=\"b\""), 15, "<child link=\"forearm\"");
  EXPECT_EQ(ErrorOf(xml), "bad.urdf:4: joint 'j' references unknown child link 'forearm'");
}

TEST(UrdfLoaderTest, TwoRoots) {
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n</robot>"),
            "bad.urdf: 2 root links (links without a parent joint): 'a' (line 2), 'b' (line 3); a URDF has "
            "exactly one root");
}

TEST(UrdfLoaderTest, LinkWithTwoParents) {
  const std::string xml =
      "<robot name=\"r\">\n"
      "  <link name=\"a\"/> <link name=\"b\"/> <link name=\"c\"/>\n"
      "  <joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"
      "  <joint name=\"ac\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint>\n"
      "  <joint name=\"bc\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint>\n"
      "</robot>";
  EXPECT_EQ(ErrorOf(xml),
            "bad.urdf:5: link 'c' has two parent joints: 'ac' (line 4) and 'bc' (line 5) (a URDF is a tree; "
            "closed chains are not supported)");
}

TEST(UrdfLoaderTest, Loop) {
  // Every link of the loop has exactly one parent, and the root 'base' is elsewhere: urdfdom
  // accepts this file silently and drops the loop.
  const std::string xml =
      "<robot name=\"r\">\n"
      "  <link name=\"base\"/> <link name=\"a\"/> <link name=\"b\"/> <link name=\"c\"/>\n"
      "  <joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"
      "  <joint name=\"bc\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint>\n"
      "  <joint name=\"ca\" type=\"fixed\"><parent link=\"c\"/><child link=\"a\"/></joint>\n"
      "</robot>";
  EXPECT_EQ(ErrorOf(xml), "bad.urdf:3: the joints form a loop: 'b' -> 'c' -> 'a' -> 'b' (closed by joint 'ab')");
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n<link name=\"a\"/>\n"
                    "<joint name=\"aa\" type=\"fixed\"><parent link=\"a\"/><child link=\"a\"/></joint></robot>"),
            "bad.urdf:3: joint 'aa' connects link 'a' to itself (a loop)");
}

TEST(UrdfLoaderTest, DuplicateNames) {
  EXPECT_EQ(ErrorOf("<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"a\"/></robot>"),
            "bad.urdf:3: link 'a' is declared twice (first (line 2))");
}

TEST(UrdfLoaderTest, ZeroAndNanAxes) {
  EXPECT_EQ(ErrorOf(TwoLinks("    <axis xyz=\"0 0 0\"/>\n" + std::string(kLimit))),
            "bad.urdf:4: joint 'j' has a zero axis");
  EXPECT_EQ(ErrorOf(TwoLinks("    <axis xyz=\"0 nan 1\"/>\n" + std::string(kLimit))),
            "bad.urdf:7: <axis> attribute xyz=\"0 nan 1\": 'nan' is not a finite number");
}

TEST(UrdfLoaderTest, NonFiniteNumbersAnywhere) {
  EXPECT_EQ(ErrorOf(TwoLinks("    <origin xyz=\"0 inf 0\"/>\n" + std::string(kLimit))),
            "bad.urdf:7: <origin> attribute xyz=\"0 inf 0\": 'inf' is not a finite number");
  EXPECT_EQ(ErrorOf(TwoLinks(kLimit, "<inertial><mass value=\"NaN\"/></inertial>")),
            "bad.urdf:3: <mass> attribute value=\"NaN\": 'NaN' is not a finite number");
  EXPECT_EQ(ErrorOf(TwoLinks("    <limit lower=\"-1\" upper=\"1e999\" effort=\"1\" velocity=\"1\"/>\n")),
            "bad.urdf:7: <limit> attribute upper=\"1e999\": '1e999' is not a finite number");
  EXPECT_EQ(ErrorOf(TwoLinks(kLimit, "<visual><geometry><box size=\"1 2\"/></geometry></visual>")),
            "bad.urdf:3: <box> attribute size=\"1 2\" has 2 numbers, expected 3");
  EXPECT_EQ(ErrorOf(TwoLinks(kLimit, "<visual><geometry><sphere radius=\"big\"/></geometry></visual>")),
            "bad.urdf:3: <sphere> attribute radius=\"big\": 'big' is not a number");
}

TEST(UrdfLoaderTest, InvertedLimits) {
  EXPECT_EQ(ErrorOf(TwoLinks("    <limit lower=\"1.5\" upper=\"-1.5\" effort=\"1\" velocity=\"1\"/>\n")),
            "bad.urdf:4: joint 'j' has inverted limits: lower 1.5 > upper -1.5");
  EXPECT_EQ(ErrorOf(TwoLinks("")), "bad.urdf:4: joint 'j' is revolute but has no <limit>");
}

TEST(UrdfLoaderTest, NegativeMassIsAnErrorBadInertiaAWarning) {
  const std::string inertia = "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/>";
  EXPECT_EQ(ErrorOf(TwoLinks(kLimit, "<inertial><mass value=\"-2\"/>" + inertia + "</inertial>")),
            "bad.urdf:3: link 'b' has negative mass -2");

  Loaded l = Load(TwoLinks(kLimit, "<inertial><mass value=\"2\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" "
                                   "iyy=\"-1\" iyz=\"0\" izz=\"1\"/></inertial>"));
  ASSERT_NE(l.model, nullptr) << l.error;
  ASSERT_EQ(l.diagnostics.entries().size(), 1u);
  EXPECT_EQ(l.diagnostics.entries()[0].severity, Severity::kWarning);
  EXPECT_EQ(l.diagnostics.entries()[0].message,
            "bad.urdf:3: link 'b' has an inertia that is not physically valid (principal moments -1, 1, 1; not "
            "positive definite)");

  l = Load(TwoLinks(kLimit, "<inertial><mass value=\"2\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" "
                            "iyy=\"1\" iyz=\"0\" izz=\"5\"/></inertial>"));
  ASSERT_NE(l.model, nullptr) << l.error;
  ASSERT_EQ(l.diagnostics.entries().size(), 1u);
  EXPECT_EQ(l.diagnostics.entries()[0].message,
            "bad.urdf:3: link 'b' has an inertia that is not physically valid (principal moments 1, 1, 5; "
            "triangle inequality violated)");
  // A massless link with zero inertia (a frame) is fine.
  l = Load(TwoLinks(kLimit, "<inertial><mass value=\"0\"/>" + std::string("<inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" "
                                                                          "iyy=\"0\" iyz=\"0\" izz=\"0\"/>") +
                                "</inertial>"));
  EXPECT_TRUE(l.diagnostics.empty()) << l.diagnostics.Format();
}

const char* kThreeJoints =
    "<robot name=\"r\">\n"
    "  <link name=\"a\"/> <link name=\"b\"/> <link name=\"c\"/> <link name=\"d\"/>\n"
    "  <joint name=\"j1\" type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/>\n"
    "    <limit lower=\"0\" upper=\"1\" effort=\"1\" velocity=\"1\"/>MIMIC1</joint>\n"
    "  <joint name=\"j2\" type=\"continuous\"><parent link=\"b\"/><child link=\"c\"/>MIMIC2</joint>\n"
    "  <joint name=\"j3\" type=\"continuous\"><parent link=\"c\"/><child link=\"d\"/>MIMIC3</joint>\n"
    "</robot>";

std::string Mimics(const std::string& m1, const std::string& m2, const std::string& m3) {
  std::string xml = kThreeJoints;
  xml.replace(xml.find("MIMIC1"), 6, m1);
  xml.replace(xml.find("MIMIC2"), 6, m2);
  xml.replace(xml.find("MIMIC3"), 6, m3);
  return xml;
}

TEST(UrdfLoaderTest, MimicPointingAtNothing) {
  EXPECT_EQ(ErrorOf(Mimics("", "<mimic joint=\"elbow\"/>", "")), "bad.urdf:5: joint 'j2' mimics unknown joint 'elbow'");
  EXPECT_EQ(ErrorOf(Mimics("", "<mimic/>", "")), "bad.urdf:5: joint 'j2': <mimic> has no joint attribute");
}

TEST(UrdfLoaderTest, MimicCycle) {
  EXPECT_EQ(ErrorOf(Mimics("", "<mimic joint=\"j3\"/>", "<mimic joint=\"j2\"/>")),
            "bad.urdf:5: mimic cycle: 'j2' -> 'j3' -> 'j2'");
  EXPECT_EQ(ErrorOf(Mimics("", "<mimic joint=\"j2\"/>", "")), "bad.urdf:5: mimic cycle: 'j2' -> 'j2'");
}

TEST(UrdfLoaderTest, MimicChainsResolveToTheirLeader) {
  Loaded l = Load(Mimics("", "<mimic joint=\"j1\" multiplier=\"2\" offset=\"0.5\"/>",
                         "<mimic joint=\"j2\" multiplier=\"-3\" offset=\"1\"/>"));
  ASSERT_NE(l.model, nullptr) << l.error;
  const RobotModel& m = *l.model;
  EXPECT_EQ(m.num_dofs(), 1) << "mimic joints are not DOFs";
  const Joint& j3 = m.joint(*m.FindJoint("j3"));
  ASSERT_TRUE(j3.mimic.has_value());
  EXPECT_EQ(m.joint(j3.mimic->leader).name, "j1");
  // j3 = -3 * j2 + 1 = -3 * (2 * j1 + 0.5) + 1 = -6 * j1 - 0.5
  EXPECT_DOUBLE_EQ(j3.mimic->multiplier, -6.0);
  EXPECT_DOUBLE_EQ(j3.mimic->offset, -0.5);
  EXPECT_EQ(j3.q_start, -1);
}

TEST(UrdfLoaderTest, UnknownJointType) {
  EXPECT_EQ(ErrorOf(TwoLinks(kLimit, "", "screw")),
            "bad.urdf:4: joint 'j' has unknown type 'screw' (expected fixed, revolute, continuous, prismatic, "
            "planar or floating)");
}

TEST(UrdfLoaderTest, UrdfdomErrorsAreCapturedAndFail) {
  // Passes the pre-pass, fails in urdfdom: a visual whose geometry has no shape.
  Loaded l = Load(TwoLinks(kLimit, "<visual><geometry/></visual>"));
  EXPECT_EQ(l.model, nullptr);
  ASSERT_TRUE(l.diagnostics.has_errors());
  EXPECT_EQ(l.diagnostics.entries().front().message.rfind("bad.urdf: urdfdom: ", 0), 0u)
      << l.diagnostics.entries().front().message;
}

TEST(UrdfLoaderTest, GazeboAndTransmissionBlocksAreIgnored) {
  std::string xml = TwoLinks(kLimit);
  xml.insert(xml.find("</robot>"),
             "<gazebo><joint name=\"screw\" type=\"screw\"><parent>a</parent><child>b</child></joint></gazebo>\n"
             "<transmission name=\"t\"><joint name=\"j\"/></transmission>\n");
  Loaded l = Load(xml);
  ASSERT_NE(l.model, nullptr) << l.error;
  EXPECT_TRUE(l.diagnostics.empty()) << l.diagnostics.Format();
}

TEST(UrdfLoaderTest, DepthFirstOrderAndMultiDofJoints) {
  const std::string xml =
      "<robot name=\"r\">\n"
      "  <link name=\"leaf\"/> <link name=\"root\"/> <link name=\"mid\"/>\n"
      "  <joint name=\"m\" type=\"floating\"><parent link=\"mid\"/><child link=\"leaf\"/></joint>\n"
      "  <joint name=\"r\" type=\"planar\"><parent link=\"root\"/><child link=\"mid\"/><axis xyz=\"0 0 1\"/></joint>\n"
      "</robot>";
  Loaded l = Load(xml);
  ASSERT_NE(l.model, nullptr) << l.error;
  const RobotModel& m = *l.model;
  EXPECT_EQ(m.link(0).name, "root");
  EXPECT_EQ(m.link(1).name, "mid");
  EXPECT_EQ(m.link(2).name, "leaf");
  ASSERT_EQ(m.num_dofs(), 9);
  EXPECT_EQ(m.dofs()[0].name, "r/x");
  EXPECT_EQ(m.dofs()[2].name, "r/yaw");
  EXPECT_EQ(m.dofs()[8].name, "m/yaw");
  EXPECT_EQ(*m.JointPath(0, 2), (std::vector<int>{0, 1}));
  EXPECT_FALSE(m.JointPath(2, 0).has_value());
}

TEST(UrdfLoaderTest, MissingFile) {
  Diagnostics d;
  auto r = LoadUrdfFile("/nonexistent/robot.urdf", {}, d);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "/nonexistent/robot.urdf: no such file");
}

// ------------------------------------------------------------------------------------------------
// Resources.

class ResourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = deimos::testing::TempDir("resources");
    // A package found by folder name, one found only by its package.xml, meshes with odd cases.
    fs::create_directories(root_ / "pkgs/by_folder/meshes");
    fs::create_directories(root_ / "pkgs/deep/renamed_dir/meshes");
    fs::create_directories(root_ / "robot");
    Touch(root_ / "pkgs/by_folder/meshes/arm.STL");
    Touch(root_ / "pkgs/deep/renamed_dir/meshes/hand.dae");
    std::ofstream(root_ / "pkgs/deep/renamed_dir/package.xml") << "<package format=\"2\">\n  <name> real_name </name>\n</package>";
    Touch(root_ / "robot/local.obj");
  }
  static void Touch(const fs::path& p) { std::ofstream(p) << "solid x\nendsolid x\n"; }
  fs::path root_;
};

TEST_F(ResourceTest, ResolvesPackagesFilesAndRelativePaths) {
  ResourceResolver r({root_ / "pkgs"});
  EXPECT_EQ(*r.Resolve("package://by_folder/meshes/arm.stl", {}), root_ / "pkgs/by_folder/meshes/arm.STL");
  EXPECT_EQ(*r.Resolve("package://real_name/meshes/hand.dae", {}), root_ / "pkgs/deep/renamed_dir/meshes/hand.dae");
  EXPECT_EQ(*r.Resolve("local.obj", root_ / "robot"), root_ / "robot/local.obj");
  EXPECT_EQ(*r.Resolve("file://" + (root_ / "robot/local.OBJ").string(), {}), root_ / "robot/local.obj");
  auto missing = r.Resolve("package://nope/x.stl", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().message,
            "package 'nope' is not on the package path (searched " + (root_ / "pkgs").string() + ")");
  EXPECT_EQ(r.Resolve("http://example.com/x.stl", {}).error().message,
            "unsupported URI scheme in 'http://example.com/x.stl' (use package://, file:// or a path)");
  // The search-path folder itself may be the package.
  ResourceResolver self({root_ / "pkgs/by_folder"});
  EXPECT_TRUE(self.Resolve("package://by_folder/meshes/arm.STL", {}).ok());
}

TEST_F(ResourceTest, SearchPathOrder) {
  setenv("DEIMOS_PACKAGE_PATH", "/d1:/d2", 1);
  setenv("ROS_PACKAGE_PATH", "/r1", 1);
  const std::vector<fs::path> extra{"/flag"};
  EXPECT_EQ(PackageSearchPath(extra), (std::vector<fs::path>{"/flag", "/d1", "/d2", "/r1"}));
  unsetenv("DEIMOS_PACKAGE_PATH");
  unsetenv("ROS_PACKAGE_PATH");
}

TEST_F(ResourceTest, MissingMeshIsReportedOnceAndTheLinkKeepsItsFrame) {
  const std::string visual = "<visual><geometry><mesh filename=\"package://by_folder/meshes/gone.stl\"/></geometry></visual>";
  const std::string xml = "<robot name=\"r\">\n  <link name=\"a\">" + visual + visual + "</link>\n  <link name=\"b\">" +
                          visual + "<collision><geometry><mesh filename=\"package://by_folder/meshes/arm.stl\"/>"
                          "</geometry></collision></link>\n"
                          "  <joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n</robot>";
  UrdfLoadOptions options;
  options.package_path = {root_ / "pkgs"};
  Loaded l = Load(xml, options);
  ASSERT_NE(l.model, nullptr) << l.error;
  ASSERT_EQ(l.diagnostics.entries().size(), 1u) << l.diagnostics.Format();
  EXPECT_EQ(l.diagnostics.entries()[0].message,
            "bad.urdf:2: link 'a': 'package://by_folder/meshes/gone.stl' not found: no file " +
                (root_ / "pkgs/by_folder/meshes/gone.stl").string() +
                " (also used by 1 other links); the link keeps its frame, this geometry is left out");
  const Link& a = l.model->link(0);
  ASSERT_EQ(a.visuals.size(), 2u);
  EXPECT_TRUE(a.visuals[0].geometry.missing);
  const Link& b = l.model->link(1);
  EXPECT_FALSE(b.collisions[0].geometry.missing);
  EXPECT_EQ(b.collisions[0].geometry.mesh_path, root_ / "pkgs/by_folder/meshes/arm.STL");

  options.strict = true;
  Loaded strict = Load(xml, options);
  EXPECT_EQ(strict.model, nullptr);
  EXPECT_EQ(strict.error,
            "bad.urdf:2: link 'a': 'package://by_folder/meshes/gone.stl' not found: no file " +
                (root_ / "pkgs/by_folder/meshes/gone.stl").string() + " (also used by 1 other links)");
}

}  // namespace
}  // namespace deimos::model

namespace deimos::model {
namespace {

// Found by the fuzzer: names with malformed entities are decoded differently by urdfdom's
// TinyXML and by tinyxml2.
TEST(UrdfLoaderTest, NameWithMalformedEntity) {
  EXPECT_EQ(ErrorOf("<robot name=\"m\">\n<link name=\"a&b\"/>\n</robot>"),
            "bad.urdf:2: link name 'a&b' is read differently by urdfdom (it holds a malformed entity or character); "
            "use plain names");
}

}  // namespace
}  // namespace deimos::model

// ------------------------------------------------------------------------------------------------
// What urdfdom-based tools and Pinocchio load must load here: oddities are warnings that say
// what was repaired, never errors.
namespace deimos::model {
namespace {

TEST(PublishedUrdfTest, AFixedJointThatStillCarriesAMimicLoadsAndTheMimicIsIgnored) {
  // A reduced model: the finger joint was fixed, its <mimic> stayed.
  const std::string xml =
      "<robot name=\"r\">\n"
      "  <link name=\"a\"/>\n"
      "  <link name=\"b\"/>\n"
      "  <link name=\"c\"/>\n"
      "  <joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\n" + std::string(kLimit) +
      "  </joint>\n"
      "  <joint name=\"f\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/>\n"
      "    <mimic joint=\"j\" multiplier=\"2\"/>\n"
      "  </joint>\n"
      "</robot>\n";
  Loaded l = Load(xml);
  ASSERT_NE(l.model, nullptr) << l.error;
  EXPECT_EQ(l.model->num_dofs(), 1);
  ASSERT_EQ(l.diagnostics.entries().size(), 1u) << l.diagnostics.Format();
  const Diagnostic& d = l.diagnostics.entries()[0];
  EXPECT_EQ(d.severity, Severity::kWarning);
  EXPECT_EQ(d.message, "bad.urdf:9: joint 'f' is fixed but has a <mimic> of 'j': the mimic is ignored");
  EXPECT_EQ(d.repair, "the mimic is ignored");
}

TEST(PublishedUrdfTest, MalformedPackageUrisResolveWithAWarning) {
  const fs::path root = deimos::testing::TempDir("uris");
  fs::create_directories(root / "pkgs/robot_description/meshes");
  std::ofstream(root / "pkgs/robot_description/meshes/base.stl") << "solid x\nendsolid x\n";
  for (const auto& [uri, odd] : std::vector<std::pair<std::string, std::string>>{
           {"package:///robot_description/meshes/base.stl", "an empty authority (package:///NAME)"},
           {"package:/robot_description/meshes/base.stl", "a missing slash (package:/NAME)"},
           {"PACKAGE://robot_description/meshes/base.stl", "an upper-case scheme"},
           {"package://robot_description\\meshes\\base.stl", "backslashes as separators"},
           {" package://robot_description/meshes/base.stl ", "white space around it"}}) {
    SCOPED_TRACE(uri);
    const std::string xml = "<robot name=\"r\">\n  <link name=\"a\">\n    <visual><geometry><mesh filename=\"" + uri +
                            "\"/></geometry></visual>\n  </link>\n</robot>\n";
    UrdfLoadOptions options;
    options.package_path = {root / "pkgs"};
    Loaded l = Load(xml, options);
    ASSERT_NE(l.model, nullptr) << l.error;
    EXPECT_FALSE(l.model->link(0).visuals[0].geometry.missing);
    EXPECT_EQ(l.model->link(0).visuals[0].geometry.mesh_path, root / "pkgs/robot_description/meshes/base.stl");
    ASSERT_EQ(l.diagnostics.entries().size(), 1u) << l.diagnostics.Format();
    EXPECT_EQ(l.diagnostics.entries()[0].message,
              "bad.urdf:3: link 'a': resource URI '" + uri + "' has " + odd +
                  ": read as 'package://robot_description/meshes/base.stl'");
  }
  // A well-formed one says nothing.
  std::string odd = "x";
  EXPECT_EQ(NormalizeUri("package://p/m.stl", &odd), "package://p/m.stl");
  EXPECT_EQ(odd, "");
  EXPECT_EQ(NormalizeUri("C:\\meshes\\m.stl", &odd), "C:/meshes/m.stl");  // a drive letter is no scheme
}

TEST(PublishedUrdfTest, InertiasPositiveDefiniteUpToRoundingAreNotWarnedAbout) {
  // Principal moments of +-1e-22 next to 1e-6: a thin rod as exported by CAD tools.
  for (const char* tiny : {"1e-22", "-1e-22", "0"}) {
    SCOPED_TRACE(tiny);
    Loaded l = Load(TwoLinks(kLimit, std::string("<inertial><mass value=\"0.1\"/><inertia ixx=\"") + tiny +
                                         "\" ixy=\"0\" ixz=\"0\" iyy=\"1e-6\" iyz=\"0\" izz=\"1e-6\"/></inertial>"));
    ASSERT_NE(l.model, nullptr) << l.error;
    EXPECT_TRUE(l.diagnostics.empty()) << l.diagnostics.Format();
  }
  // Relative, not absolute: the same shape a million times smaller is still fine, and a real
  // defect at that scale is still found.
  Loaded small = Load(TwoLinks(kLimit, "<inertial><mass value=\"0.1\"/><inertia ixx=\"-1e-28\" ixy=\"0\" ixz=\"0\" "
                                       "iyy=\"1e-12\" iyz=\"0\" izz=\"1e-12\"/></inertial>"));
  EXPECT_TRUE(small.diagnostics.empty()) << small.diagnostics.Format();
  Loaded bad = Load(TwoLinks(kLimit, "<inertial><mass value=\"0.1\"/><inertia ixx=\"1e-13\" ixy=\"0\" ixz=\"0\" "
                                     "iyy=\"1e-13\" iyz=\"0\" izz=\"1e-12\"/></inertial>"));
  EXPECT_EQ(bad.diagnostics.entries().size(), 1u) << bad.diagnostics.Format();
}

}  // namespace
}  // namespace deimos::model
