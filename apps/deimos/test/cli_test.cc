// The `deimos` command line as a user runs it: exit codes, the documented JSON, messages.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using CliRun = deimos::testing::CommandResult;

CliRun Deimos(const std::string& args) { return deimos::testing::RunCommand(std::string(DEIMOS_BINARY) + " " + args); }

std::string Pr2() { return (deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path).string(); }
std::string PackagePath() { return "--package-path " + (deimos::testing::SharedDir() / "robots").string(); }

// `deimos bench AREA --json` output: one object per line, each with `fields`.
std::vector<json> JsonLines(const std::string& out, std::initializer_list<const char*> fields) {
  std::vector<json> objects;
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    objects.push_back(json::parse(line));
    for (const char* field : fields) EXPECT_TRUE(objects.back().contains(field)) << field << " in " << line;
  }
  return objects;
}

TEST(CliTest, InspectJsonHasTheDocumentedFields) {
  CliRun r = Deimos("inspect " + Pr2() + " " + PackagePath() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["loaded"], true);
  EXPECT_EQ(j["name"], "pr2");
  EXPECT_EQ(j["links"], 99);
  EXPECT_EQ(j["joints"], 98);
  EXPECT_EQ(j["joint_types"]["continuous"], 19);
  ASSERT_EQ(j["dofs"].size(), 39u);
  bool saw_unbounded = false;
  for (const json& d : j["dofs"]) {
    ASSERT_TRUE(d.contains("name") && d.contains("type") && d.contains("lower") && d.contains("upper"));
    if (d["type"] == "continuous") {
      EXPECT_TRUE(d["lower"].is_null() && d["upper"].is_null());
      saw_unbounded = true;
    }
    if (d["name"] == "torso_lift_joint") {
      EXPECT_DOUBLE_EQ(d["lower"].get<double>(), 0.0);
      EXPECT_DOUBLE_EQ(d["upper"].get<double>(), 0.33);
    }
  }
  EXPECT_TRUE(saw_unbounded);
  EXPECT_EQ(j["mimic"].size(), 6u);
  EXPECT_EQ(j["chains"][0]["root"], "torso_lift_link");
  EXPECT_EQ(j["chains"][0]["tip"], "r_wrist_roll_link");
  EXPECT_EQ(j["chains"][0]["dofs"], 7);
  EXPECT_EQ(j["tree"].size(), 99u);
  ASSERT_EQ(j["diagnostics"].size(), 2u);
  EXPECT_EQ(j["diagnostics"][0]["severity"], "warning");
  EXPECT_FALSE(j.contains("poses"));
}

TEST(CliTest, InspectFkWithPose) {
  CliRun r = Deimos("inspect " + Pr2() + " " + PackagePath() + " --json --fk --pose torso_lift_joint=0.1 --pose r_shoulder_pan_joint=0.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["poses"].size(), 99u);
  const json& torso = j["poses"]["torso_lift_link"];
  EXPECT_NEAR(torso["xyz"][2].get<double>(), 0.890675, 1e-12);
  const json& pan = j["poses"]["r_shoulder_pan_link"]["quat_xyzw"];
  EXPECT_NEAR(pan[2].get<double>(), std::sin(0.25), 1e-12);
  EXPECT_NEAR(pan[3].get<double>(), std::cos(0.25), 1e-12);
}

TEST(CliTest, InspectTextShowsTreeChainsAndDiagnostics) {
  CliRun r = Deimos("inspect " + (deimos::testing::SharedDir() / deimos::testing::kSharedRobots[3].path).string() + " " +
                 PackagePath());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("links 57, joints 56"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("torso -> right_wrist  (7 DOF)"), std::string::npos);
  EXPECT_NE(r.out.find("└─ "), std::string::npos);
  EXPECT_NE(r.out.find("PEDESTAL.DAE' not found"), std::string::npos);
}

TEST(CliTest, BrokenRobotFailsWithTheMessage) {
  const fs::path dir = deimos::testing::TempDir("cli_bad");
  std::ofstream(dir / "bad.urdf") << "<robot name=\"r\">\n  <link name=\"a\"/>\n  <joint name=\"j\" type=\"fixed\">\n"
                                     "    <parent link=\"a\"/><child link=\"forearm\"/>\n  </joint>\n</robot>\n";
  CliRun r = Deimos("inspect " + (dir / "bad.urdf").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find((dir / "bad.urdf").string() + ":3: joint 'j' references unknown child link 'forearm'"),
            std::string::npos)
      << r.err;
  CliRun j = Deimos("inspect " + (dir / "bad.urdf").string() + " --json");
  EXPECT_EQ(j.exit_code, 1);
  const json out = json::parse(j.out);
  EXPECT_EQ(out["loaded"], false);
  EXPECT_EQ(out["diagnostics"][0]["severity"], "error");
  EXPECT_EQ(out["diagnostics"][0]["line"], 3);
}

// What other tools load loads here too; --json names every repair with its place and what was done.
TEST(CliTest, InspectJsonReportsEveryRepair) {
  const fs::path dir = deimos::testing::TempDir("cli_repairs");
  fs::create_directories(dir / "pkgs/arm_description/meshes");
  std::ofstream(dir / "pkgs/arm_description/meshes/link.stl") << "solid x\nendsolid x\n";
  std::ofstream(dir / "reduced.urdf")
      << "<robot name=\"r\">\n"
         "  <link name=\"a\">\n"
         "    <visual><geometry><mesh filename=\"package:///arm_description/meshes/link.stl\"/></geometry></visual>\n"
         "  </link>\n"
         "  <link name=\"b\"/>\n  <link name=\"c\"/>\n"
         "  <joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\n"
         "    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n"
         "  <joint name=\"f\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/>\n"
         "    <mimic joint=\"j\"/></joint>\n"
         "</robot>\n";
  CliRun r = Deimos("inspect " + (dir / "reduced.urdf").string() + " --package-path " + (dir / "pkgs").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  ASSERT_EQ(out["repairs"].size(), 2u) << out["diagnostics"].dump(2);
  EXPECT_EQ(out["repairs"][0]["line"], 10);  // the joints are read first, the resources after
  EXPECT_EQ(out["repairs"][0]["repair"], "the mimic is ignored");
  EXPECT_EQ(out["repairs"][1]["line"], 3);
  EXPECT_EQ(out["repairs"][1]["repair"], "read as 'package://arm_description/meshes/link.stl'");
  EXPECT_EQ(out["dofs"].size(), 1u);
}

TEST(CliTest, UsageErrorsExitWith2) {
  EXPECT_EQ(Deimos("inspect " + Pr2() + " " + PackagePath() + " --fk --pose elbow=1").exit_code, 2);
  CliRun mimic = Deimos("inspect " + Pr2() + " " + PackagePath() + " --fk --pose r_gripper_r_finger_joint=1");
  EXPECT_EQ(mimic.exit_code, 2);
  EXPECT_NE(mimic.err.find("is a mimic joint; set its leader 'r_gripper_l_finger_joint'"), std::string::npos) << mimic.err;
  EXPECT_EQ(Deimos("inspect").exit_code, 2);
  EXPECT_EQ(Deimos("bench nosuch").exit_code, 2);
}

TEST(CliTest, ProjectPr2NeedsNoPackagePath) {
  CliRun r = Deimos("inspect " + (deimos::testing::SourceDir() / "robots/pr2/pr2.urdf").string() + " --strict --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["links"], 99);
}

TEST(CliTest, BenchModelPrintsOneJsonObjectPerRobot) {
  CliRun r = Deimos("bench model --json --repeat 2 --shared " + deimos::testing::SharedDir().string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto objects = JsonLines(r.out, {"area", "robot", "links", "dofs", "load_ms", "fk_us", "kdl_fk_us", "kdl_over_deimos"});
  for (const json& j : objects) EXPECT_GT(j["fk_us"].get<double>(), 0);
  EXPECT_EQ(objects.size(), 7u);
}

TEST(CliTest, ExportWritesAGlbAndASummary) {
  const fs::path out = deimos::testing::TempDir("cli_export") / "pr2.glb";
  CliRun r = Deimos("export " + Pr2() + " " + PackagePath() + " -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + out.string() + ": 99 links, "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" textures, "), std::string::npos);
  std::ifstream in(out, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic, 4), "glTF");
  // Baxter's missing pedestal: reported, left out, still exported.
  CliRun baxter = Deimos("export " + (deimos::testing::SharedDir() / deimos::testing::kSharedRobots[3].path).string() +
                         " " + PackagePath() + " -o " + out.string());
  EXPECT_EQ(baxter.exit_code, 0) << baxter.err;
  EXPECT_NE(baxter.out.find("1 visuals left out"), std::string::npos) << baxter.out;
  EXPECT_NE(baxter.err.find("PEDESTAL.DAE' not found"), std::string::npos);
  // Usage errors.
  EXPECT_EQ(Deimos("export " + Pr2() + " " + PackagePath() + " -o " + out.string() + " --pose nothing=1").exit_code, 2);
  EXPECT_EQ(Deimos("export " + Pr2() + " " + PackagePath() + " -o " + out.string() + " --format obj").exit_code, 2);
  EXPECT_EQ(Deimos("export " + Pr2() + " " + PackagePath() + " -o /nonexistent/dir/x.glb").exit_code, 1);
}

TEST(CliTest, BenchExportPrintsTheDocumentedFields) {
  CliRun r = Deimos("bench export --json --repeat 1 --shared " + deimos::testing::SharedDir().string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(JsonLines(r.out, {"area", "robot", "links", "vertices", "textures", "bytes", "load_s", "export_s", "total_s"}).size(),
            7u);
}

TEST(CliTest, BenchIkPrintsTheDocumentedFields) {
  CliRun r = Deimos("bench ik --json --targets 30 --seconds 2 --chain ur5 --chain kinova --solver deimos --solver kdl "
                    "--shared " + deimos::testing::SharedDir().string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int random = 0, stream = 0;
  for (const json& j : JsonLines(r.out, {"area", "chain", "solver", "test", "samples", "success_pct", "mean_us",
                                         "median_us", "p99_us"})) {
    const std::string line = j.dump();
    EXPECT_EQ(j["area"], "ik");
    EXPECT_TRUE(j["solver"] == "deimos" || j["solver"] == "kdl");
    if (j["test"] == "random") {
      ++random;
      EXPECT_EQ(j["samples"], 30);
    } else {
      ++stream;
      EXPECT_EQ(j["samples"], 180);
      EXPECT_TRUE(j.contains("max_jump_rad") && j.contains("jumps_over_0_2") && j.contains("over_speed_frames") &&
                  j.contains("reconfiguring_frames"))
          << line;
      if (j["test"] == "speed") {  // ours, every joint held to its URDF speed
        EXPECT_EQ(j["solver"], "deimos");
        EXPECT_EQ(j["over_speed_frames"], 0) << line;
        EXPECT_EQ(j["jumps_over_0_2"], 0) << line;
      }
    }
    if (j["solver"] == "deimos") {
      EXPECT_EQ(j["success_pct"], 100.0) << line;
    }
  }
  EXPECT_EQ(random, 4);
  EXPECT_EQ(stream, 6);  // deimos unbounded and at the robot's speed, kdl unbounded; two chains
}

}  // namespace

namespace {

std::string Script(const char* name) {
  return (deimos::testing::SourceDir() / "worlds/kitchen/scripts" / name).string();
}

TEST(CliSimTest, AScriptedEpisodePrintsItsEventsAndWhereThingsEnded) {
  CliRun r = Deimos("sim --script " + Script("cup_to_island.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("deimos sim: pr2 in deimos_kitchen, script cup_to_island, 90 Hz"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("grasp_begin  right gripper, cup"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("support_begin  cup on island"), std::string::npos) << r.out;
  const size_t at = r.out.find("cup      at (");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(std::stod(r.out.substr(at + 13)), -1.30, 0.01) << "the cup ends at the island's place: " << r.out;
}

// deimos world generate writes a folder that stands alone (URDF, world, card, textures, objects),
// the same for the same seed; a bad option is a clear error; the lobby's catalog takes the world.
TEST(CliWorldTest, GenerateWritesAKitchenThatLoadsAndIsTheSameForItsSeed) {
  const std::filesystem::path dir = deimos::testing::TempDir("cli_world");
  CliRun r = Deimos("world generate --seed 5 -o " + (dir / "a").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("kitchen_5.json: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("room; bowl, cup, spoon from "), std::string::npos) << r.out;
  for (const char* f : {"kitchen_5.urdf", "kitchen_5.json", "tasks/breakfast.json", "textures/wood.png", "objects/cup.urdf"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "a" / f)) << f;
  }
  ASSERT_EQ(Deimos("world generate --seed 5 -o " + (dir / "b").string()).exit_code, 0);
  auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(read(dir / "a/kitchen_5.urdf"), read(dir / "b/kitchen_5.urdf"));
  EXPECT_EQ(read(dir / "a/kitchen_5.json"), read(dir / "b/kitchen_5.json"));
  CliRun many = Deimos("world generate --seed 7 --count 3 -o " + (dir / "many").string());
  ASSERT_EQ(many.exit_code, 0) << many.err;
  for (const char* k : {"kitchen_7", "kitchen_8", "kitchen_9"}) EXPECT_TRUE(std::filesystem::exists(dir / "many" / k / (std::string(k) + ".json"))) << k;
  CliRun bad = Deimos("world generate --seed 1 --min-height 1.2 -o " + (dir / "bad").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--min-height and --max-height: expected 0.5 <= min <= max <= 1.3 m"), std::string::npos) << bad.err;
  CliRun sim = Deimos("sim --world " + (dir / "a/kitchen_5.json").string() + " --script " + Script("open_drawer.json"));
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  EXPECT_NE(sim.out.find("in kitchen_5"), std::string::npos) << sim.out;
}

// Across worlds the conditions are embodied, transfer and heuristic; another is refused, naming them.
TEST(CliWorldTest, EvalAcrossWorldsRefusesAConditionOfOneWorld) {
  const std::filesystem::path dir = deimos::testing::TempDir("cli_eval_worlds");
  CliRun r = Deimos("eval --kitchens 1 --conditions embodied,rearranged --work " + dir.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("'rearranged' is not a condition across worlds (embodied, transfer, heuristic)"), std::string::npos) << r.err;
}

TEST(CliSimTest, TheReachModelAndTheArmScalingAreChosenOnTheCommandLine) {
  // The same session under our reach model and the 2020 reference's: the resting hand the
  // PR2 cannot fold to detaches the arm only under the strict one.
  const auto detaches = [](const CliRun& r) {
    int n = 0;
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) n += json::parse(line).value("event", "") == "detached";
    return n;
  };
  CliRun nearest = Deimos("sim --json --script " + Script("cup_to_island.json"));
  CliRun strict = Deimos("sim --json --reach strict --script " + Script("cup_to_island.json"));
  ASSERT_EQ(nearest.exit_code, 0) << nearest.err;
  ASSERT_EQ(strict.exit_code, 0) << strict.err;
  EXPECT_EQ(detaches(nearest), 0);
  EXPECT_GT(detaches(strict), 0);
  CliRun text = Deimos("sim --duration 0.2 --reach strict --scaled-arms");
  EXPECT_NE(text.out.find("90 Hz, reach strict, arms scaled"), std::string::npos) << text.out;
  CliRun bad = Deimos("sim --reach loose");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--reach: loose not in {nearest,strict}"), std::string::npos) << bad.err;
}

TEST(CliSimTest, JsonIsOneObjectPerEventThenASummary) {
  CliRun r = Deimos("sim --json --script " + Script("open_drawer.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<json> lines;
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  ASSERT_GT(lines.size(), 2u);
  bool grasped = false;
  for (size_t i = 0; i + 1 < lines.size(); ++i) {
    EXPECT_TRUE(lines[i].contains("time") && lines[i].contains("event")) << lines[i];
    if (lines[i]["event"] == "grasp_begin") {
      grasped = true;
      EXPECT_EQ(lines[i]["gripper"], "right");
      EXPECT_EQ(lines[i]["furniture_link"], "drawer_handle");
    }
  }
  EXPECT_TRUE(grasped);
  const json& summary = lines.back()["summary"];
  for (const char* f : {"ticks", "simulated_s", "wall_s", "tick_p50_ms", "tick_p99_ms", "objects"}) EXPECT_TRUE(summary.contains(f)) << f;
  EXPECT_EQ(summary["objects"].size(), 3u);
  EXPECT_EQ(summary["objects"][0]["on"], "sink_area");
}

// --task-card judges the run as the task game does: when it became done, each place's verdict,
// the furniture's joints at the end.
TEST(CliSimTest, ATaskCardJudgesTheRun) {
  const std::string card = (deimos::testing::SourceDir() / "worlds/kitchen/tasks/open_drawer.json").string();
  CliRun r = Deimos("sim --json --script " + Script("open_drawer.json") + " --task-card " + card);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<json> lines;
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  ASSERT_GT(lines.size(), 2u);
  int done = 0;
  for (const json& line : lines) done += line.value("event", "") == "task_done";
  EXPECT_EQ(done, 1);
  const json& summary = lines.back()["summary"];
  EXPECT_NEAR(summary["furniture"]["drawer_joint"].get<double>(), 0.29, 0.03);
  EXPECT_EQ(summary["task"]["name"], "open-drawer");
  EXPECT_TRUE(summary["task"]["done"].get<bool>());
  EXPECT_EQ(summary["task"]["score"]["placed"], 1);
  // The same as text; a card that is not the world's is an error naming its file and field.
  CliRun text = Deimos("sim --script " + Script("cup_to_island.json") + " --task-card " +
                       (deimos::testing::SourceDir() / "worlds/kitchen/tasks/cup_in_drawer.json").string());
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("task cup-in-drawer: not done"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("cup      not placed: placed_out_of_place"), std::string::npos) << text.out;
  const fs::path dir = deimos::testing::TempDir("cli_sim_card");
  std::ofstream(dir / "card.json") << R"({"name": "x", "places": [{"object": "cup", "link": "shelf", "xyz": [0, 0, 0]}]})";
  CliRun bad = Deimos("sim --task-card " + (dir / "card.json").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find((dir / "card.json").string() + ": places[0].link: 'shelf' is not a link of the furniture"), std::string::npos) << bad.err;
}

// deimos profile: what it found and how sure, then the profile (here written with -o, and loaded
// back by `deimos sim`, which drives the PR2 with it); a URDF without an arm is a clear error.
TEST(CliProfileTest, ProposesAProfileThatServesAndSaysHowSureItIs) {
  const fs::path dir = deimos::testing::TempDir("cli_profile");
  const std::string pr2 = (deimos::testing::SourceDir() / "robots/pr2/pr2.urdf").string();
  CliRun r = Deimos("profile " + pr2 + " -o " + (dir / "pr2.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("arm right: torso_lift_link -> r_wrist_roll_link (7 joints)  [sure:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("torso: torso_lift_joint  [sure:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rest: the middle of each arm joint's range  [guess:"), std::string::npos) << r.out;
  CliRun sim = Deimos("sim --duration 0.5 --profile " + (dir / "pr2.json").string());
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  CliRun j = Deimos("profile --json " + pr2);
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const json out = json::parse(j.out);
  EXPECT_EQ(out["profile"]["arms"].size(), 2u);
  EXPECT_EQ(out["findings"][0]["part"], "base");
  const std::string kitchen = (deimos::testing::SourceDir() / "worlds/kitchen/kitchen.urdf").string();
  CliRun none = Deimos("profile " + kitchen);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find(kitchen + ": robot 'deimos_kitchen' has no arm"), std::string::npos) << none.err;
}

TEST(CliSimTest, BadInputIsAClearError) {
  const fs::path dir = deimos::testing::TempDir("cli_sim");
  std::ofstream(dir / "bad.json") << R"({"steps": [{"do": "walk_to", "xy": [1, 2]}]})";
  CliRun bad = Deimos("sim --script " + (dir / "bad.json").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find((dir / "bad.json").string() + ": steps[0].yaw: missing"), std::string::npos) << bad.err;
  CliRun world = Deimos("sim --world " + (dir / "nope.json").string());
  EXPECT_EQ(world.exit_code, 1);
  EXPECT_NE(world.err.find("nope.json: cannot read the world file"), std::string::npos) << world.err;
}

TEST(CliSimTest, BenchSimPrintsTheDocumentedFields) {
  CliRun r = Deimos("bench sim --json --repeat 1 --shared " + deimos::testing::SharedDir().string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto objects = JsonLines(r.out, {"area", "scenario", "world", "ticks", "geoms", "events", "world_p50_us", "world_p99_us",
                                         "world_max_us", "session_p50_us", "session_p99_us", "goal_p99_us", "goal_met"});
  EXPECT_EQ(objects.size(), 7u);
  for (const json& j : objects) EXPECT_GT(j["world_p50_us"].get<double>(), 0);
}

}  // namespace

namespace {

TEST(CliServeTest, BenchServePrintsTheDocumentedFields) {
  CliRun r = Deimos("bench serve --json --seconds 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto objects = JsonLines(r.out, {"area", "tick_phase", "seconds", "inputs", "inputs_applied", "latency_p50_ms",
                                         "latency_p99_ms", "tick_p50_ms", "tick_p99_ms", "input_ticks", "late_ticks",
                                         "spectators", "kB_per_s_per_spectator", "kB_per_s_operator"});
  ASSERT_EQ(objects.size(), 2u) << "the fixed phase and input as it arrives, side by side";
  EXPECT_EQ(objects[0]["tick_phase"], "fixed");
  EXPECT_EQ(objects[1]["tick_phase"], "input");
  for (const json& j : objects) {
    EXPECT_GT(j["inputs_applied"].get<int>(), 100);
    EXPECT_GT(j["kB_per_s_per_spectator"].get<double>(), 10);
  }
  EXPECT_EQ(objects[0]["input_ticks"], 0) << "a fixed grid never starts a tick for an input";
  EXPECT_GT(objects[1]["input_ticks"].get<int>(), 100) << "the operator's inputs started the ticks";
}

TEST(CliServeTest, ServeRefusesToBindBeyondLoopback) {
  CliRun r = Deimos("serve --bind 0.0.0.0 --port 0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("serving beyond this machine needs TLS (--tls-cert/--tls-key or --tls-self-signed) and a --token"), std::string::npos) << r.err;
}

TEST(CliServeTest, ServeRefusesASpillFolderThatIsNotThere) {
  CliRun r = Deimos("serve --port 0 --spill-dir /nonexistent/spill");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--spill-dir: Directory does not exist: /nonexistent/spill"), std::string::npos) << r.err;
}

}  // namespace

namespace {

TEST(CliEpisodesTest, RecordListShowExportDelete) {
  const fs::path dir = deimos::testing::TempDir("cli_episodes");
  const std::string db = (dir / "e.db").string();
  CliRun sim = Deimos("sim --record " + db + " --task 'cup to island' --script " + Script("cup_to_island.json"));
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  EXPECT_NE(sim.out.find("recording episode 1 into " + db), std::string::npos) << sim.out;
  CliRun list = Deimos("episodes --db " + db + " list");
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_NE(list.out.find("cup to island"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("1338"), std::string::npos) << "frames: " << list.out;
  CliRun show = Deimos("episodes --db " + db + " show 1");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("grasp_begin      cup / right"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("complete"), std::string::npos);
  EXPECT_NE(show.out.find("pick-and-place 1: cup from sink_area to island, right gripper"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("    stood at ("), std::string::npos) << show.out;
  const std::string jsonl = (dir / "e.jsonl").string();
  CliRun exp = Deimos("episodes --db " + db + " export 1 --links -o " + jsonl);
  ASSERT_EQ(exp.exit_code, 0) << exp.err;
  std::ifstream in(jsonl);
  std::string line;
  int frames = 0, events = 0;
  json first, frame, first_frame;
  std::vector<json> picks;
  while (std::getline(in, line)) {
    json j = json::parse(line);
    if (j["type"] == "episode") first = j;
    if (j["type"] == "event") ++events;
    if (j["type"] == "frame") {
      if (++frames == 1) first_frame = j;
      frame = j;
    }
    if (j["type"] == "pick_and_place") picks.push_back(j);
  }
  // The pick-and-place, with what learning it needs: the cup from where it stood at the start
  // (untouched until grasped), to where it stands at the end; the robot behind it, within reach.
  ASSERT_EQ(picks.size(), 1u);
  const json& pick = picks[0];
  EXPECT_EQ(pick["object"], "cup");
  EXPECT_EQ(pick["from"], "sink_area");
  EXPECT_EQ(pick["to"], "island");
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(pick["object_at_grasp"][k].get<double>(), first_frame["objects"]["cup"][k].get<double>(), 0.01) << k;
    EXPECT_NEAR(pick["object_placed"][k].get<double>(), frame["objects"]["cup"][k].get<double>(), 0.01) << k;
  }
  for (const char* at : {"object_in_base_at_grasp", "object_in_base_at_release"}) {
    EXPECT_GT(pick[at][0].get<double>(), 0.3) << at << ": in front of the robot";
    EXPECT_LT(std::hypot(pick[at][0].get<double>(), pick[at][1].get<double>()), 1.0) << at << ": within the PR2's reach";
  }
  EXPECT_LT(pick["grasp_start"].get<double>(), pick["grasp"].get<double>());
  EXPECT_GT(pick["lift_off"].get<double>(), pick["grasp"].get<double>() + 0.1) << "lifted by the arm, not at the grasp";
  EXPECT_LT(pick["lift_off"].get<double>(), pick["release"].get<double>());
  EXPECT_LT(pick["grasp"].get<double>(), pick["release"].get<double>());
  EXPECT_EQ(pick["object_in_palm"].size(), 7u);
  EXPECT_EQ(first["task"], "cup to island");
  EXPECT_EQ(frames, 1338);
  EXPECT_GT(events, 5);
  EXPECT_EQ(frame["links"].size(), 99u) << "every link, derived";
  EXPECT_TRUE(frame["objects"].contains("cup"));
  // NEEM and HDF5 through the command line (their content: export_test).
  EXPECT_EQ(Deimos("episodes --db " + db + " export 1 --format hdf5").exit_code, 2) << "needs -o";
  CliRun neem = Deimos("episodes --db " + db + " export 1 --format neem -o " + (dir / "neem").string());
  ASSERT_EQ(neem.exit_code, 0) << neem.err;
  EXPECT_NE(neem.out.find("5 actions"), std::string::npos) << neem.out;
  EXPECT_TRUE(fs::exists(dir / "neem/tf/roslog/tf.bson"));
  CliRun h5 = Deimos("episodes --db " + db + " export 1 --and 1 --format hdf5 -o " + (dir / "e.hdf5").string());
  ASSERT_EQ(h5.exit_code, 0) << h5.err;
  EXPECT_NE(h5.out.find("wrote 2 episodes"), std::string::npos) << h5.out;
  EXPECT_GT(fs::file_size(dir / "e.hdf5"), 100000u);
  // A progress bar only on a terminal: none into the pipe above, one on script(1)'s pseudo-terminal.
  EXPECT_EQ(h5.err.find("frames"), std::string::npos) << h5.err;
  const auto tty = deimos::testing::RunCommand("script -qec \"" + std::string(DEIMOS_BINARY) + " episodes --db " + db +
                                               " export 1 --format hdf5 -o " + (dir / "tty.hdf5").string() + "\" /dev/null");
  ASSERT_EQ(tty.exit_code, 0) << tty.out << tty.err;
  EXPECT_NE(tty.out.find("\rHDF5 " + (dir / "tty.hdf5").string() + " [########################################] 100%  1338/1338 frames"),
            std::string::npos) << tty.out;
  EXPECT_EQ(Deimos("episodes --db " + db + " export 1 --format owl -o x").exit_code, 2);
  // copy: into another store, as a spill file is brought back.
  const std::string other = (dir / "other.db").string();
  CliRun copy = Deimos("episodes --db " + db + " copy 1 --to " + other);
  ASSERT_EQ(copy.exit_code, 0) << copy.err;
  EXPECT_NE(copy.out.find("copied episode 1 (1338 frames"), std::string::npos) << copy.out;
  CliRun copied = Deimos("episodes --db " + other + " list");
  EXPECT_NE(copied.out.find("1338"), std::string::npos) << copied.out;
  EXPECT_EQ(copied.out.find("cut off"), std::string::npos) << "a complete episode stays complete: " << copied.out;
  EXPECT_EQ(Deimos("episodes --db " + db + " delete 1").exit_code, 0);
  EXPECT_EQ(Deimos("episodes --db " + db + " show 1").exit_code, 1);
  // Not an episode file.
  std::ofstream(dir / "notes.txt") << "hello";
  CliRun bad = Deimos("episodes --db " + (dir / "notes.txt").string() + " list");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("notes.txt: not a Deimos episode database"), std::string::npos) << bad.err;
}

// A spill file's rest goes back into the cut-off episode in PostgreSQL: the same episode
// recorded into both, then cut at tick 600 (the database keeps the first part, the file the rest).
TEST(CliEpisodesTest, CopyIntoACutOffEpisodeInPostgresql) {
  const fs::path dir = deimos::testing::TempDir("cli_copy_into");
  const std::string url = deimos::testing::PostgresDatabase("main", "t_cli_into_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  const std::string spill = (dir / "spill.db").string();
  for (const std::string& where : {url, spill}) {
    CliRun sim = Deimos("sim --record '" + where + "' --task cup --script " + Script("cup_to_island.json"));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
  }
  ASSERT_EQ(deimos::testing::RunCommand("psql '" + url + "' -qc 'DELETE FROM frames WHERE tick > 600' -c 'DELETE FROM events"
                                        " WHERE t > 600 / 90.0' -c 'UPDATE episodes SET complete = false'").exit_code, 0);
  ASSERT_EQ(deimos::testing::RunCommand("/usr/bin/python3 -c \"import sqlite3; c = sqlite3.connect('" + spill +
                                        "'); c.execute('DELETE FROM frames WHERE tick <= 600'); c.execute('DELETE FROM events"
                                        " WHERE t <= 600 / 90.0'); c.commit()\"").exit_code, 0);
  CliRun cut = Deimos("episodes --db '" + url + "' list");
  EXPECT_NE(cut.out.find("(cut off)"), std::string::npos) << cut.out;
  CliRun copy = Deimos("episodes --db " + spill + " copy 1 --to '" + url + "' --into 1");
  ASSERT_EQ(copy.exit_code, 0) << copy.err;
  EXPECT_NE(copy.out.find("copied episode 1 (738 frames, "), std::string::npos) << copy.out;  // 1338 - 600
  CliRun whole = Deimos("episodes --db '" + url + "' list");
  EXPECT_NE(whole.out.find(" 1338 "), std::string::npos) << whole.out;
  EXPECT_EQ(whole.out.find("(cut off)"), std::string::npos) << whole.out;
  CliRun show = Deimos("episodes --db '" + url + "' show 1");
  EXPECT_NE(show.out.find("grasp_end        cup / right"), std::string::npos) << "the events of both parts: " << show.out;
  // Once complete it takes no more.
  EXPECT_EQ(Deimos("episodes --db " + spill + " copy 1 --to '" + url + "' --into 1").exit_code, 1);
}

TEST(CliEpisodesTest, BenchRecordPrintsTheDocumentedFields) {
  CliRun r = Deimos("bench record --json --seconds 1");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto objects = JsonLines(r.out, {"area", "store", "frames", "seconds", "frames_per_s", "realtime_factor", "mb_per_episode_minute"});
  ASSERT_EQ(objects.size(), 2u) << "SQLite and PostgreSQL (a server scripts/postgres starts)";
  EXPECT_EQ(objects[0]["store"], "sqlite");
  EXPECT_EQ(objects[1]["store"], "postgresql");
  for (const auto& o : objects) EXPECT_GT(o["realtime_factor"].get<double>(), 1.0) << o.dump();
}

}  // namespace

// demos generate → learn → eval, end to end on the smallest set, and eval's JSON fields
// (docs/benchmarks.md). Judged by what the program says, not by how fast it ran.
TEST(CliTest, EvalPrintsTheDocumentedFields) {
  const std::string work = deimos::testing::TempDir("cli_eval").string();
  const CliRun demos = Deimos("demos generate --objects cup --per-object 1 --seed 3 --db " + work + "/d.db");
  ASSERT_EQ(demos.exit_code, 0) << demos.err;
  EXPECT_NE(demos.out.find("1 episodes into"), std::string::npos) << demos.out;
  const CliRun learned = Deimos("learn --db " + work + "/d.db -o " + work + "/skills.json");
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  EXPECT_NE(learned.out.find("cup"), std::string::npos) << learned.out;
  const CliRun bad = Deimos("eval --conditions embodied,teleport --runs 1");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("teleport"), std::string::npos) << bad.err;
  const CliRun r = Deimos("eval --conditions embodied,hands-only --feet-offsets 0.15 --sweep-runs 1 --runs 1 --seeds 1 "
                          "--per-object 1 -j 1 --json --work " + work + "/eval --report " + work + "/report.html");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int conditions = 0, trials = 0, sweeps = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);  // every line is one JSON object
    if (j["type"] == "sweep") {
      ++sweeps;
      EXPECT_EQ(j["feet_offset"], 0.15);
      EXPECT_EQ(j["per_object"]["trials"], 3);
    } else if (j["type"] == "condition") {
      ++conditions;
      for (const char* f : {"condition", "note", "trials", "per_object", "full_runs", "objects", "failures",
                            "base_candidates_fetch", "base_candidates_deliver", "ik_calls_per_object", "planning_ms",
                            "sim_seconds_per_object", "wall_seconds_per_object", "real_time_factor", "trials_per_minute"}) {
        EXPECT_TRUE(j.contains(f)) << f;
      }
      EXPECT_EQ(j["trials"], 1);
      EXPECT_EQ(j["per_object"]["trials"], 3);
      EXPECT_EQ(j["per_object"]["wilson95"].size(), 2u);
      EXPECT_LE(j["per_object"]["wilson95"][0].get<double>(), j["per_object"]["rate"].get<double>());
      EXPECT_TRUE(j["planning_ms"].contains("p99"));
    } else if (j["type"] == "trial") {
      ++trials;
      EXPECT_EQ(j["objects"].size(), 3u);
      EXPECT_TRUE(j["objects"][0].contains("reason"));
    }
  }
  EXPECT_EQ(sweeps, 1);
  EXPECT_EQ(conditions, 2);
  EXPECT_EQ(trials, 2);
  std::ifstream report(work + "/report.html");
  std::stringstream html;
  html << report.rdbuf();
  EXPECT_NE(html.str().find("<svg"), std::string::npos);
}
