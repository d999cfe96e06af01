// The project's kitchen in MuJoCo 2.2.2: the world file loads, MuJoCo accepts the generated
// MJCF, the objects fall onto the sink-area counter and rest there, upright.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/sim/base_path.h"
#include "deimos/sim/collision_checker.h"
#include "deimos/sim/kitchen_generator.h"
#include "deimos/sim/simulation.h"

namespace deimos::sim {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<WorldState> MakeWorld(const WorldModel& w, std::shared_ptr<const model::RobotModel> robot = nullptr) {
  auto m = SimModel::Create(w, std::move(robot));
  EXPECT_TRUE(m.ok()) << m.error().message;
  if (!m.ok()) return nullptr;
  return std::make_unique<WorldState>(*m);
}

// A robot of ../shared by its name in kSharedRobots, its package:// meshes resolved (or left
// out: without `meshes`, its links collide through nothing).
std::shared_ptr<const model::RobotModel> SharedRobot(const std::string& name, bool meshes = true) {
  const fs::path shared = deimos::testing::SharedDir();
  model::UrdfLoadOptions options;
  options.package_path = {shared / "robots"};
  options.resolve_resources = meshes;
  for (const auto& r : deimos::testing::kSharedRobots) {
    if (r.name != name) continue;
    Diagnostics d;
    auto robot = model::LoadUrdfFile(shared / r.path, options, d);
    EXPECT_TRUE(robot.ok()) << d.Format();
    return robot.ok() ? *robot : nullptr;
  }
  ADD_FAILURE() << "no shared robot '" << name << "'";
  return nullptr;
}

WorldModel Kitchen() {
  Diagnostics d;
  auto w = LoadWorld(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.json", {}, d);
  EXPECT_TRUE(w.ok()) << w.error().message;
  EXPECT_TRUE(d.empty()) << d.Format();
  return *w;
}

TEST(WorldTest, KitchenLoads) {
  const WorldModel w = Kitchen();
  EXPECT_EQ(w.name, "deimos_kitchen");
  ASSERT_EQ(w.objects.size(), 3u);
  EXPECT_EQ(w.objects[0].name, "cup");
  EXPECT_EQ(w.objects[1].name, "bowl");
  EXPECT_EQ(w.objects[2].name, "spoon");
  // Realistic masses: a cup, a bowl and a spoon.
  EXPECT_NEAR(w.objects[0].model->link(0).inertial->mass, 0.25, 1e-12);
  EXPECT_NEAR(w.objects[1].model->link(0).inertial->mass, 0.30, 1e-12);
  EXPECT_NEAR(w.objects[2].model->link(0).inertial->mass, 0.04, 1e-12);
  // The furniture: sink area, island, dining table, and a drawer on a prismatic joint with a handle.
  for (const char* link : {"sink_area", "island", "dining_table", "drawer", "drawer_handle"}) {
    EXPECT_TRUE(w.furniture->FindLink(link)) << link;
  }
  EXPECT_EQ(w.furniture->joint(*w.furniture->FindJoint("drawer_joint")).type, model::JointType::kPrismatic);
}

// A world's content hash is its files' bytes: the same files give the same hash, another world
// or one byte more in its furniture another.
TEST(WorldTest, TheContentHashIsThatOfTheFiles) {
  const WorldModel w = Kitchen();
  EXPECT_EQ(w.content_hash.size(), 16u);
  EXPECT_EQ(Kitchen().content_hash, w.content_hash);
  Diagnostics d;
  auto other = LoadWorld(deimos::testing::SourceDir() / "worlds/kitchen/kitchen_rearranged.json", {}, d);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->content_hash, w.content_hash);
  const std::filesystem::path dir = deimos::testing::TempDir("world_hash");
  std::filesystem::copy(deimos::testing::SourceDir() / "worlds/kitchen", dir / "kitchen", std::filesystem::copy_options::recursive);
  auto copied = LoadWorld(dir / "kitchen/kitchen.json", {}, d);
  ASSERT_TRUE(copied.ok());
  EXPECT_EQ(copied->content_hash, w.content_hash) << "where the files are is not in it";
  std::ofstream(dir / "kitchen/kitchen.urdf", std::ios::app) << "\n";
  auto edited = LoadWorld(dir / "kitchen/kitchen.json", {}, d);
  ASSERT_TRUE(edited.ok());
  EXPECT_NE(edited->content_hash, w.content_hash);
}

TEST(WorldTest, BadWorldFilesGiveClearErrors) {
  const fs::path dir = deimos::testing::TempDir("world");
  fs::copy(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.urdf", dir / "kitchen.urdf");
  auto error = [&](const std::string& json) {
    std::ofstream(dir / "w.json") << json;
    Diagnostics d;
    auto w = LoadWorld(dir / "w.json", {}, d);
    EXPECT_FALSE(w.ok());
    return w.ok() ? std::string() : w.error().message;
  };
  const std::string file = (dir / "w.json").string();
  EXPECT_EQ(error("{}"), file + ": furniture: missing (the furniture URDF)");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [{"name": "cup", "urdf": "nope.urdf"}]})"),
            file + ": objects[0].urdf: " + (dir / "nope.urdf").string() + ": no such file");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [{"name": "k", "urdf": "kitchen.urdf"}]})"),
            file + ": objects[0].urdf: an object is one link (this one has 6)");
  fs::copy(deimos::testing::SourceDir() / "worlds/kitchen/objects/cup.urdf", dir / "cup.urdf");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [{"name": "cup", "urdf": "cup.urdf", "spawn": {"xyz": [1, 2]}}]})"),
            file + ": objects[0].spawn.xyz: expected [x, y, z]");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [{"name": "cup", "urdf": "cup.urdf"}, {"name": "cup", "urdf": "cup.urdf"}]})"),
            file + ": objects[1].name: 'cup' is used twice");
  EXPECT_EQ(error("{\"furniture\": ").rfind(file + ": not valid JSON: ", 0), 0u);
  // What the fuzzer (fuzz_world) found: these used to terminate the program.
  EXPECT_EQ(error("8888888888888"), file + ": expected a JSON object (name, furniture, robot_start, floor, objects)");
  EXPECT_EQ(error(R"({"name": 7, "furniture": "kitchen.urdf"})"), file + ": name: expected a string");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "robot_start": 3})"),
            file + ": robot_start: expected {\"xyz\": [x, y, z], \"yaw\": radians}");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "robot_start": {"yaw": "left"}})"),
            file + ": robot_start.yaw: expected a number (radians)");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [7]})"), file + ": objects[0]: expected {\"name\", \"urdf\", \"spawn\"}");
  EXPECT_EQ(error(R"({"furniture": "kitchen.urdf", "objects": [{"name": "cup", "urdf": "cup.urdf", "spawn": 1}]})"),
            file + ": objects[0].spawn: expected {\"xyz\": [x, y, z], \"rpy\": [r, p, y]}");
  EXPECT_EQ(error("[1e5555]").rfind(file + ": not valid JSON: ", 0), 0u) << "a number too large for a double";
}

TEST(SimulationTest, MujocoAcceptsTheKitchenAndObjectsRestOnTheCounter) {
  const WorldModel w = Kitchen();
  auto sim = MakeWorld(w);
  ASSERT_TRUE(sim);
  WorldState& s = *sim;
  ASSERT_EQ(s.model().num_objects(), 3);
  s.Step(2.0);
  EXPECT_NEAR(s.time(), 2.0, 1e-6);
  for (int i = 0; i < s.model().num_objects(); ++i) {
    const RigidTransform X = s.ObjectPose(i);
    const RigidTransform& spawn = w.objects[i].X_WO_spawn;
    SCOPED_TRACE(w.objects[i].name);
    EXPECT_LT((X.translation() - spawn.translation()).head<2>().norm(), 0.01) << "stays where it was put";
    EXPECT_NEAR(X.translation().z(), 0.90, 0.003) << "rests on the counter top (0.90 m), not through it";
    EXPECT_GT((X.linear() * Eigen::Vector3d::UnitZ()).z(), std::cos(0.05)) << "upright";
    EXPECT_LT(s.ObjectSpeed(i), 1e-3) << "at rest";
  }
  EXPECT_NEAR(s.JointPosition("drawer_joint"), 0.0, 1e-3) << "the drawer stays closed";
  EXPECT_TRUE(std::isnan(s.JointPosition("no_such_joint")));
}

TEST(SimulationTest, DeterministicAndResettable) {
  const WorldModel w = Kitchen();
  auto a = MakeWorld(w);
  auto b = MakeWorld(w);
  ASSERT_TRUE(a && b);
  a->Step(0.5);
  b->Step(0.5);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a->ObjectPose(i).matrix(), b->ObjectPose(i).matrix());
  a->Reset();
  EXPECT_EQ(a->time(), 0.0);
  EXPECT_LT((a->ObjectPose(0).translation() - w.objects[0].X_WO_spawn.translation()).norm(), 1e-12);
}

TEST(SimulationTest, MujocoWarningsAreReportedNotPrinted) {
  SimOptions options;
  options.mjcf.max_contacts = 2;  // the objects on the counter need more
  auto model = SimModel::Create(Kitchen(), nullptr, {}, options);
  ASSERT_TRUE(model.ok());
  WorldState s(*model);
  EXPECT_TRUE(s.Warnings().empty());
  s.Step(0.1);
  const auto warnings = s.Warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].rfind("too many contacts (MjcfOptions::max_contacts): ", 0), 0u) << warnings[0];
  s.Reset();
  EXPECT_TRUE(s.Warnings().empty());
}

// MuJoCo's contact and constraint buffers are sized from the world (3 objects, the kitchen's
// furniture joints) unless the options give them; the kitchen's objects come to rest within them.
TEST(SimulationTest, ContactAndConstraintBuffersAreSizedFromTheWorld) {
  const WorldModel w = Kitchen();
  auto mjcf = GenerateMjcf(w);
  ASSERT_TRUE(mjcf.ok());
  const int njmax = 250 + 100 * 3 + 2 * w.furniture->num_dofs();
  EXPECT_NE(mjcf->find("<size nconmax=\"150\" njmax=\"" + std::to_string(njmax) + "\"/>"), std::string::npos);
  WorldModel more = w;
  more.objects.push_back(more.objects[0]);
  more.objects.back().name = "cup2";
  auto bigger = GenerateMjcf(more);
  ASSERT_TRUE(bigger.ok());
  EXPECT_NE(bigger->find("<size nconmax=\"180\" njmax=\"" + std::to_string(njmax + 100) + "\"/>"), std::string::npos);
  MjcfOptions given;
  given.max_contacts = 7;
  given.max_constraints = 9;
  auto set = GenerateMjcf(w, given);
  ASSERT_TRUE(set.ok());
  EXPECT_NE(set->find("<size nconmax=\"7\" njmax=\"9\"/>"), std::string::npos);
  auto model = SimModel::Create(w);
  ASSERT_TRUE(model.ok());
  WorldState s(*model);
  s.Step(2.0);
  EXPECT_TRUE(s.Warnings().empty()) << s.Warnings()[0];
}

TEST(SimulationTest, MjcfKeepsJointsLimitsAndNames) {
  auto mjcf = GenerateMjcf(Kitchen());  // what SimModel::mjcf() holds
  ASSERT_TRUE(mjcf.ok());
  EXPECT_NE(mjcf->find("<joint name=\"deimos_kitchen/drawer_joint\" type=\"slide\" axis=\"-1 0 0\" range=\"0 0.4\" "
                       "damping=\"5\" frictionloss=\"0.5\"/>"),
            std::string::npos);
  EXPECT_NE(mjcf->find("<freejoint name=\"cup/free\"/>"), std::string::npos);
  EXPECT_NE(mjcf->find("<body name=\"deimos_kitchen/sink_area\""), std::string::npos);
}


std::shared_ptr<const model::RobotModel> ProjectPr2() {
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto r = model::LoadUrdfFile(deimos::testing::SourceDir() / "robots/pr2/pr2.urdf", options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return *r;
}

// The PR2's arms tucked in (its standard "tuck arms" posture).
std::vector<double> Tucked(const model::RobotModel& pr2) {
  std::vector<double> q = pr2.ZeroConfiguration();
  const std::pair<const char*, double> joints[] = {
      {"r_shoulder_pan_joint", -0.06}, {"r_shoulder_lift_joint", 1.25}, {"r_upper_arm_roll_joint", -1.79},
      {"r_elbow_flex_joint", -1.68},   {"r_forearm_roll_joint", -1.73}, {"r_wrist_flex_joint", -0.1},
      {"l_shoulder_pan_joint", 0.06},  {"l_shoulder_lift_joint", 1.25}, {"l_upper_arm_roll_joint", 1.79},
      {"l_elbow_flex_joint", -1.68},   {"l_forearm_roll_joint", 1.73},  {"l_wrist_flex_joint", -0.1}};
  for (const auto& [name, value] : joints) q[*pr2.FindDof(name)] = value;
  return q;
}

RigidTransform Base(double x, double y, double yaw) {
  return MakeTransformRpy(Eigen::Vector3d(x, y, 0), Eigen::Vector3d(0, 0, yaw));
}

// A wall with a door 0.84 m wide: the PR2's square base (0.67 m) passes it facing the door, not
// turned 45 degrees (0.95 m across). To a goal beyond it turned 45 degrees, the base planner
// crosses as the robot stands and turns after the door (turning first, no path crosses within
// the cells it may search); every pose of the path touches nothing.
TEST(BasePathTest, ThroughANarrowDoorAsItStandsThenTurned) {
  const std::string urdf = R"(<robot name="door"><link name="room">
    <collision><origin xyz="2.0 2.92 0.5"/><geometry><box size="0.2 5.0 1.0"/></geometry></collision>
    <collision><origin xyz="2.0 -2.92 0.5"/><geometry><box size="0.2 5.0 1.0"/></geometry></collision>
    </link></robot>)";
  Diagnostics d;
  auto furniture = model::LoadUrdfString(urdf, "door.urdf", {}, d);
  ASSERT_TRUE(furniture.ok()) << d.Format();
  WorldModel w = Kitchen();
  w.furniture = *furniture;
  w.objects.clear();
  w.task.reset();
  w.floor = true;
  auto robot = ProjectPr2();
  auto m = SimModel::Create(w, robot);
  ASSERT_TRUE(m.ok()) << m.error().message;
  WorldState state(*m);
  CollisionChecker checker(*m);
  checker.Update(state);
  const std::vector<double> q = Tucked(*robot);
  BasePlanOptions o;
  o.max_cells = 4000;
  const RigidTransform from = Base(0.5, 0, 0), to = Base(3.5, 0, M_PI / 4);
  EXPECT_FALSE(BaseMotionFree(checker, from, to, q, {}, o)) << "turning in the door";
  auto plan = PlanBase(checker, from, to, q, {}, o);
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  ASSERT_GE(plan->path.size(), 3u);
  EXPECT_TRUE(plan->path.back().isApprox(to, 1e-9));
  Obstacles touching;
  touching.margin = 0;
  for (size_t i = 0; i + 1 < plan->path.size(); ++i) {
    EXPECT_TRUE(BaseMotionFree(checker, plan->path[i], plan->path[i + 1], q, touching, o)) << "segment " << i;
    const double x0 = plan->path[i].translation().x(), x1 = plan->path[i + 1].translation().x();
    if (x0 < 2.0 && x1 > 2.0) {  // the segment through the door: facing it
      EXPECT_NEAR(YawOf(plan->path[i]), 0.0, 1e-9) << "segment " << i;
      EXPECT_NEAR(YawOf(plan->path[i + 1]), 0.0, 1e-9) << "segment " << i;
    }
  }
}

TEST(RobotSimulationTest, ThePr2StandsInTheKitchenTouchingNothing) {
  const WorldModel w = Kitchen();
  auto robot = ProjectPr2();
  auto sim = MakeWorld(w, robot);
  ASSERT_TRUE(sim);
  // Placed there at once (a step from the zero configuration, arms forward, would swing them
  // through the drawer: contacts of that step).
  sim->PlaceRobot(w.X_WB_start, Tucked(*robot));
  sim->SetRobotTarget(w.X_WB_start, Tucked(*robot));
  sim->Step(1.0);
  std::vector<RobotContact> contacts;
  sim->RobotFurnitureContacts(contacts);
  for (const auto& c : contacts) {
    ADD_FAILURE() << robot->link(c.robot_link).name << " touches " << w.furniture->link(c.furniture_link).name;
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(sim->ObjectPose(i).translation().z(), 0.90, 0.003);
}

TEST(RobotSimulationTest, TheFullPr2CollidesThroughItsStlMeshes) {
  // The real PR2 description: its collisions are STL meshes (MuJoCo collides their convex hulls).
  const auto pr2 = SharedRobot("pr2");
  ASSERT_TRUE(pr2);
  const WorldModel w = Kitchen();
  auto model = SimModel::Create(w, pr2);
  ASSERT_TRUE(model.ok()) << model.error().message;
  EXPECT_NE((*model)->mjcf().find("type=\"mesh\""), std::string::npos);
  EXPECT_NE((*model)->mjcf().find(".stl\""), std::string::npos);
  WorldState s(*model);
  std::vector<RobotContact> contacts;
  bool base = false;
  for (double x = 0.4; x >= -0.8; x -= 0.02) {  // backwards into the island
    s.SetRobotTarget(Base(x, 0, 3.14159), Tucked(*pr2));
    s.Step(1.0 / 90);
    s.RobotFurnitureContacts(contacts);
    for (const auto& c : contacts) base = base || pr2->link(c.robot_link).name == "base_link";
  }
  EXPECT_TRUE(base) << "the base mesh meets the island";
}

TEST(RobotSimulationTest, AColladaCollisionMeshIsAClearError) {
  const fs::path dir = deimos::testing::TempDir("dae_collision");
  std::ofstream(dir / "part.dae") << "<COLLADA/>";
  std::ofstream(dir / "robot.urdf") << R"(<?xml version="1.0"?>
<robot name="r"><link name="base"><collision><geometry><mesh filename="part.dae"/></geometry></collision></link></robot>
)";
  model::UrdfLoadOptions options;
  Diagnostics d;
  auto robot = model::LoadUrdfFile(dir / "robot.urdf", options, d);
  ASSERT_TRUE(robot.ok()) << d.Format();
  auto model = SimModel::Create(Kitchen(), *robot);
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.error().message.find("link 'base': collision mesh "), std::string::npos) << model.error().message;
  EXPECT_NE(model.error().message.find("part.dae: MuJoCo 2.2 reads STL and OBJ collision meshes, not this (`deimos simplify` "
                                       "turns meshes into primitives)"),
            std::string::npos)
      << model.error().message;
  // Given a reader (the session gives assimp's), its error is the message; its vertices, the mesh.
  SimOptions sim_options;
  sim_options.mjcf.read_mesh = [](const fs::path& p) -> Result<std::vector<Eigen::Vector3f>> {
    return InvalidInput(p.string() + ": cannot read mesh: no geometry");
  };
  model = SimModel::Create(Kitchen(), *robot, {}, sim_options);
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.error().message.find("link 'base': collision mesh "), std::string::npos) << model.error().message;
  EXPECT_NE(model.error().message.find("part.dae: cannot read mesh: no geometry"), std::string::npos) << model.error().message;
  sim_options.mjcf.read_mesh = [](const fs::path&) -> Result<std::vector<Eigen::Vector3f>> {
    return std::vector<Eigen::Vector3f>{{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}, {0, 0, 0.1f}};
  };
  model = SimModel::Create(Kitchen(), *robot, {}, sim_options);
  ASSERT_TRUE(model.ok()) << model.error().message;
  EXPECT_NE((*model)->mjcf().find("vertex=\"0 0 0 0.100000001 0 0 0 0.100000001 0 0 0 0.100000001\""), std::string::npos)
      << (*model)->mjcf();
}

TEST(RobotSimulationTest, DrivingIntoTheIslandIsACollisionOfTheBase) {
  const WorldModel w = Kitchen();
  auto robot = ProjectPr2();
  auto sim = MakeWorld(w, robot);
  ASSERT_TRUE(sim);
  const std::vector<double> q = Tucked(*robot);
  sim->PlaceRobot(Base(0.4, 0, 3.14159), q);  // tucked from the start (not swung in through the drawer)
  std::vector<RobotContact> contacts;
  // Backwards towards the island (its front face at x = -1.02 m), the base box 0.334 m from its
  // centre: it touches at x = -0.686 m.
  double base_depth = 0;
  std::string first;
  for (double x = 0.4; x >= -0.85; x -= 0.02) {
    sim->SetRobotTarget(Base(x, 0, 3.14159), q);
    sim->Step(1.0 / 90);
    sim->RobotFurnitureContacts(contacts);
    for (const auto& c : contacts) {
      const std::string& link = robot->link(c.robot_link).name;
      EXPECT_EQ(w.furniture->link(c.furniture_link).name, "island") << link;
      if (first.empty()) first = link;
      if (link == "base_link") base_depth = std::max(base_depth, c.depth);
    }
  }
  EXPECT_TRUE(first == "base_link" || first.find("caster") != std::string::npos) << "first to touch: " << first;
  EXPECT_GT(base_depth, 0.03) << "the base's collision with the island is reported with its depth";
}

TEST(RobotSimulationTest, TheRobotPushesObjects) {
  WorldModel w = Kitchen();
  w.objects.resize(1);  // the cup, on the floor in front of the robot
  w.objects[0].X_WO_spawn = MakeTransformRpy(Eigen::Vector3d(1.0, 0, 0), Eigen::Vector3d::Zero());
  auto robot = ProjectPr2();
  auto sim = MakeWorld(w, robot);
  ASSERT_TRUE(sim);
  const std::vector<double> q = robot->ZeroConfiguration();  // arms forward, above the cup
  sim->Step(0.5);
  const Eigen::Vector3d before = sim->ObjectPose(0).translation();
  for (double x = 0.4; x <= 0.9; x += 0.01) {
    sim->SetRobotTarget(Base(x, 0, 0), q);
    sim->Step(1.0 / 90);
  }
  sim->Step(1.0);
  const Eigen::Vector3d after = sim->ObjectPose(0).translation();
  EXPECT_GT(after.x() - before.x(), 0.1) << "the base pushed the cup along";
  EXPECT_THROW(sim->SetRobotTarget(Base(0, 0, 0), std::vector<double>(3, 0.0)), std::invalid_argument);
}

TEST(SimulationEventsTest, ObjectsComeToRestOnTheSinkAreaAndThenNothingHappens) {
  const WorldModel w = Kitchen();
  auto sim = MakeWorld(w);
  ASSERT_TRUE(sim);
  std::vector<Event> all;
  for (int tick = 0; tick < 90; ++tick) {  // 1 s at 90 Hz
    sim->Step(1.0 / 90);
    all.insert(all.end(), sim->events().begin(), sim->events().end());
  }
  // Each object lands once on the sink area and stays (no flicker of begin/end).
  std::vector<int> landed(3, 0);
  for (const auto& e : all) {
    ASSERT_EQ(e.type, EventType::kSupportBegin) << ToString(e.type);
    EXPECT_EQ(w.furniture->link(e.furniture_link).name, "sink_area");
    ++landed[e.object];
  }
  EXPECT_EQ(landed, (std::vector<int>{1, 1, 1}));
  sim->Step(1.0);
  EXPECT_TRUE(sim->events().empty());
}

TEST(SimulationEventsTest, CollisionsBeginAndEndWithTheRobotPart) {
  const WorldModel w = Kitchen();
  auto robot = ProjectPr2();
  auto sim = MakeWorld(w, robot);
  ASSERT_TRUE(sim);
  const std::vector<double> q = Tucked(*robot);
  sim->PlaceRobot(Base(0.4, 0, 3.14159), q);  // tucked from the start (not swung in through the drawer)
  std::vector<Event> all;
  auto drive = [&](double from, double to) {
    const double step = from < to ? 0.02 : -0.02;
    for (double x = from; step > 0 ? x <= to : x >= to; x += step) {
      sim->SetRobotTarget(Base(x, 0, 3.14159), q);
      sim->Step(1.0 / 90);
      for (const auto& e : sim->events()) {
        if (e.type == EventType::kCollisionBegin || e.type == EventType::kCollisionEnd) all.push_back(e);
      }
    }
  };
  drive(0.4, -0.8);  // into the island
  drive(-0.8, 0.4);  // and out again
  int begins = 0, ends = 0;
  bool base = false;
  for (const auto& e : all) {
    EXPECT_EQ(w.furniture->link(e.furniture_link).name, "island");
    begins += e.type == EventType::kCollisionBegin;
    ends += e.type == EventType::kCollisionEnd;
    base = base || (e.type == EventType::kCollisionBegin && robot->link(e.robot_link).name == "base_link");
  }
  EXPECT_GT(begins, 0);
  EXPECT_EQ(begins, ends) << "every collision that began also ended";
  EXPECT_TRUE(base) << "the base's collision is an event with the base as the robot part";
}


// ---------------------------------------------------------------------------------------------
// Grasping, with a robot made for it: a palm on two slides (lift, reach) and two fingers that
// slide apart (the second a mimic of the first), in a world with a floor and a 4 cm cube.

struct GraspWorld {
  std::shared_ptr<const model::RobotModel> robot;
  WorldModel world;
  int lift = -1, reach = -1, finger = -1;  // DOFs
};

// The cube is `width` wide across the fingers (the open fingers 10 cm apart).
GraspWorld MakeGraspWorld(double width = 0.04) {
  const fs::path dir = deimos::testing::TempDir("grasp_world");
  std::ofstream(dir / "robot.urdf") << R"(<?xml version="1.0"?>
<robot name="grasper">
  <link name="base"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="mast"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="2" effort="1" velocity="1"/></joint>
  <link name="mast"/>
  <joint name="reach" type="prismatic"><parent link="mast"/><child link="palm"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="2" effort="1" velocity="1"/></joint>
  <link name="palm"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.04 0.14 0.02"/></geometry></collision></link>
  <joint name="finger_l_joint" type="prismatic"><parent link="palm"/><child link="finger_l"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="1" velocity="1"/></joint>
  <link name="finger_l"><collision><origin xyz="0 0.005 0"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>
  <joint name="finger_r_joint" type="prismatic"><parent link="palm"/><child link="finger_r"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="1" velocity="1"/><mimic joint="finger_l_joint"/></joint>
  <link name="finger_r"><collision><origin xyz="0 -0.005 0"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>
</robot>
)";
  std::ofstream(dir / "floor.urdf") << R"(<?xml version="1.0"?>
<robot name="room"><link name="floor"><collision><origin xyz="0 0 -0.05"/><geometry><box size="6 6 0.1"/></geometry></collision></link></robot>
)";
  std::ofstream(dir / "cube.urdf") << R"(<?xml version="1.0"?>
<robot name="cube"><link name="cube">
  <inertial><mass value="0.1"/><inertia ixx="2.7e-5" ixy="0" ixz="0" iyy="2.7e-5" iyz="0" izz="2.7e-5"/></inertial>
  <collision><origin xyz="0 0 0.02"/><geometry><box size="0.04 )" << width << R"( 0.04"/></geometry></collision>
</link></robot>
)";
  std::ofstream(dir / "world.json") << R"({"name": "grasp", "furniture": "floor.urdf", "robot_start": {"xyz": [0.5, 0, 0]},
    "objects": [{"name": "cube", "urdf": "cube.urdf", "spawn": {"xyz": [0.8, 0, 0]}}]})";
  GraspWorld g;
  Diagnostics d;
  model::UrdfLoadOptions options;
  auto robot = model::LoadUrdfFile(dir / "robot.urdf", options, d);
  EXPECT_TRUE(robot.ok()) << (robot.ok() ? "" : robot.error().message);
  g.robot = *robot;
  auto world = LoadWorld(dir / "world.json", {}, d);
  EXPECT_TRUE(world.ok()) << (world.ok() ? "" : world.error().message);
  g.world = *world;
  g.lift = *g.robot->FindDof("lift");
  g.reach = *g.robot->FindDof("reach");
  g.finger = *g.robot->FindDof("finger_l_joint");
  return g;
}

class GraspTest : public ::testing::Test {
 protected:
  void SetUp() override { Start(SimOptions{}); }
  void Start(const SimOptions& options, double cube_width = 0.04) {
    g_ = MakeGraspWorld(cube_width);
    auto model = SimModel::Create(g_.world, g_.robot, {{"hand", {g_.finger}, {0.05}, {0.0}}}, options);
    ASSERT_TRUE(model.ok()) << model.error().message;
    state_ = std::make_unique<WorldState>(*model);
    q_ = g_.robot->ZeroConfiguration();
    events_.clear();
    Move(0.1, 0.0, 0.0, 0.2);  // up, fingers open
    Move(0.1, 0.3, 0.0, 0.2);  // over the cube
  }
  // Grasp the cube, carry it 30 cm up and 50 cm on, put it down, let go and back off.
  void PickAndPlace() {
    Move(0.02, 0.3, 0.0, 0.3);
    Move(0.02, 0.3, 1.0, 0.4);
    Move(0.32, 0.3, 1.0, 0.5);
    Move(0.32, 0.8, 1.0, 0.8);
    Move(0.0205, 0.8, 1.0, 0.6);
    Move(0.0205, 0.8, 0.0, 0.3);
    Move(0.3, 0.5, 0.0, 0.6);
    Move(0.3, 0.5, 0.0, 1.0);
  }
  // Moves linearly to (lift, reach, trigger) over `seconds`, tick by tick, collecting events.
  void Move(double lift, double reach, double trigger, double seconds, double base_x = 0.5) {
    const double lift0 = q_[g_.lift], reach0 = q_[g_.reach], trigger0 = 1 - q_[g_.finger] / 0.05;
    const int ticks = std::max(1, static_cast<int>(std::lround(seconds * 90)));
    for (int i = 1; i <= ticks; ++i) {
      const double s = static_cast<double>(i) / ticks;
      q_[g_.lift] = lift0 + s * (lift - lift0);
      q_[g_.reach] = reach0 + s * (reach - reach0);
      q_[g_.finger] = 0.05 * (1 - (trigger0 + s * (trigger - trigger0)));
      state_->SetRobotTarget(MakeTransformRpy(Eigen::Vector3d(base_x, 0, 0), Eigen::Vector3d::Zero()), q_);
      state_->Step(1.0 / 90);
      events_.insert(events_.end(), state_->events().begin(), state_->events().end());
    }
  }
  int Count(EventType type) const {
    return static_cast<int>(std::count_if(events_.begin(), events_.end(), [&](const Event& e) { return e.type == type; }));
  }
  RigidTransform CubeInPalm() const {
    kinematics::KinematicsData fk(*g_.robot);
    kinematics::ForwardKinematics(*g_.robot, fk, state_->robot_q(), state_->X_WB());
    return fk.X_WL(*g_.robot->FindLink("palm")).inverse() * state_->ObjectPose(0);
  }

  GraspWorld g_;
  std::unique_ptr<WorldState> state_;
  std::vector<double> q_;
  std::vector<Event> events_;
};

TEST_F(GraspTest, TheFingersStopAtTheObjectAndHoldItExactly) {
  // Down around the cube: the palm's origin 2 cm above the floor, the fingers from 0 to 4 cm.
  Move(0.02, 0.3, 0.0, 0.3);
  events_.clear();
  Move(0.02, 0.3, 1.0, 0.4);  // squeeze
  ASSERT_EQ(Count(EventType::kGraspBegin), 1);
  EXPECT_EQ(state_->held_object(0), 0);
  EXPECT_EQ(state_->holder(0), 0);
  // Closed on a 4 cm cube, each finger stops 2 cm from the middle (within a physics step's travel).
  EXPECT_NEAR(state_->robot_q()[g_.finger], 0.02, 0.0005) << "the fingers did not close through the cube";
  const WorldState::Grip grip = state_->GripOf(0);
  EXPECT_EQ(grip.fingers_touching, 2);
  EXPECT_LT(grip.depth, 0.0005);
  // Lift it 30 cm and carry it 50 cm: it follows the palm exactly.
  const RigidTransform X_PO = CubeInPalm();
  Move(0.32, 0.3, 1.0, 0.5);
  Move(0.32, 0.8, 1.0, 0.5);
  EXPECT_LT((CubeInPalm().translation() - X_PO.translation()).norm(), 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(CubeInPalm().linear().transpose() * X_PO.linear()).angle(), 1e-9);
  EXPECT_NEAR(state_->ObjectPose(0).translation().z(), 0.30, 0.002);
  EXPECT_EQ(state_->support(0).first, -1) << "held, not supported";
  EXPECT_NEAR(state_->robot_q()[g_.finger], 0.02, 0.0005) << "still stopped at the cube";
}

TEST_F(GraspTest, OpeningReleasesItAndADroppedObjectIsReported) {
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 1.0, 0.4);
  ASSERT_EQ(state_->held_object(0), 0);
  Move(0.32, 0.3, 1.0, 0.5);
  events_.clear();
  Move(0.32, 0.3, 0.0, 0.3);  // open, 30 cm up
  EXPECT_EQ(state_->held_object(0), -1);
  Move(0.32, 0.3, 0.0, 1.5);  // it falls
  ASSERT_EQ(Count(EventType::kGraspEnd), 1);
  ASSERT_EQ(Count(EventType::kDropped), 1);
  ASSERT_EQ(Count(EventType::kFellToFloor), 1);
  const auto dropped = std::find_if(events_.begin(), events_.end(), [](const Event& e) { return e.type == EventType::kDropped; });
  EXPECT_NEAR(dropped->value, 0.30, 0.01) << "the fall height";
  EXPECT_EQ(dropped->object, 0);
  EXPECT_NEAR(state_->ObjectPose(0).translation().z(), 0.0, 0.002) << "on the floor";
  EXPECT_EQ(Count(EventType::kSupportBegin), 1);
}

TEST_F(GraspTest, APlacedObjectIsNotDroppedAndTheFingersFollowTheTriggerAgain) {
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 1.0, 0.4);
  Move(0.05, 0.3, 1.0, 0.3);
  Move(0.0205, 0.6, 1.0, 0.6);  // put it down 30 cm further, 0.5 mm above the floor
  events_.clear();
  Move(0.0205, 0.6, 0.0, 0.3);
  Move(0.0205, 0.6, 0.0, 0.5);
  EXPECT_EQ(Count(EventType::kGraspEnd), 1);
  EXPECT_EQ(Count(EventType::kDropped), 0) << "put down, not dropped";
  EXPECT_NEAR(state_->robot_q()[g_.finger], 0.05, 1e-9) << "open again";
  EXPECT_NEAR(state_->ObjectPose(0).translation().x(), 1.1, 0.003);
  EXPECT_LT(state_->ObjectSpeed(0), 1e-3);
}

TEST_F(GraspTest, AReleasedObjectKeepsTheHandsVelocity) {
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 1.0, 0.4);
  Move(0.32, 0.3, 1.0, 0.5);
  // Swing forward at 1 m/s and let go on the way.
  Move(0.32, 0.5, 1.0, 0.2);
  Move(0.32, 0.55, 0.0, 0.05);
  EXPECT_EQ(state_->held_object(0), -1);
  Move(0.32, 0.55, 0.0, 1.0);
  // It flew on: 0.25 s of falling from 30 cm at about 1 m/s carries it some 20 cm beyond.
  EXPECT_GT(state_->ObjectPose(0).translation().x(), 0.5 + 0.55 + 0.12);
}

TEST_F(GraspTest, ClosingOnNothingGraspsNothing) {
  Move(0.02, 0.6, 0.0, 0.3);  // beside the cube
  Move(0.02, 0.6, 1.0, 0.4);
  EXPECT_EQ(Count(EventType::kGraspBegin), 0);
  EXPECT_EQ(state_->held_object(0), -1);
  EXPECT_NEAR(state_->robot_q()[g_.finger], 0.0, 1e-9) << "closed all the way";
}

// Fingers that stop within SimOptions::release_margin of open (an object nearly as wide as the
// open gripper) let go when the gripper opens all the way: on held-out seeds a cup held so by
// its rim used to stay in the PR2's gripper for good.
TEST_F(GraspTest, AWideObjectIsLetGoWhenTheGripperOpensAllTheWay) {
  Start(SimOptions{}, 0.096);  // touched 2 mm in from open: at 4 % of the closure
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 0.5, 0.4);
  ASSERT_EQ(state_->held_object(0), 0);
  EXPECT_LT(1 - state_->robot_q()[g_.finger] / 0.05, SimOptions{}.release_margin) << "stopped within the margin";
  Move(0.02, 0.3, 0.0, 0.3);
  EXPECT_EQ(state_->held_object(0), -1);
  EXPECT_EQ(Count(EventType::kGraspEnd), 1);
}

TEST_F(GraspTest, ResetLetsGo) {
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 1.0, 0.4);
  ASSERT_EQ(state_->held_object(0), 0);
  state_->Reset();
  EXPECT_EQ(state_->held_object(0), -1);
  EXPECT_EQ(state_->time(), 0.0);
  EXPECT_LT((state_->ObjectPose(0).translation() - Eigen::Vector3d(0.8, 0, 0)).norm(), 1e-9);
}

// Sleeping: a tick in which nothing can happen is not stepped, and that changes nothing.
TEST_F(GraspTest, TicksInWhichNothingCanHappenSleepAndChangeNothing) {
  PickAndPlace();
  const std::vector<Event> asleep = events_;
  const RigidTransform X_WO = state_->ObjectPose(0);
  const long slept = state_->slept_steps(), steps = state_->steps();
  SimOptions awake;
  awake.sleep = false;
  Start(awake);
  PickAndPlace();
  EXPECT_EQ(state_->slept_steps(), 0);
  // Asleep: the cube at rest while the hand is above it (at least 5 cm clear), the carry high
  // above the floor, the cube at rest after the hand has backed off. Awake: around the grasp,
  // the placing and the settling.
  EXPECT_GT(slept, steps / 4) << slept << " of " << steps;
  EXPECT_LT(slept, steps * 3 / 4) << slept << " of " << steps;
  ASSERT_EQ(asleep.size(), events_.size());
  for (size_t i = 0; i < events_.size(); ++i) {
    EXPECT_EQ(asleep[i].type, events_[i].type) << i;
    EXPECT_NEAR(asleep[i].time, events_[i].time, 1e-9) << ToString(events_[i].type);
  }
  EXPECT_LT((state_->ObjectPose(0).translation() - X_WO.translation()).norm(), 1e-4);
  EXPECT_LT(Eigen::AngleAxisd(state_->ObjectPose(0).linear().transpose() * X_WO.linear()).angle(), 1e-3);
  EXPECT_NEAR(X_WO.translation().x(), 1.3, 0.003) << "put down where the hand was";
}

TEST_F(GraspTest, AFallingObjectNeverSleeps) {
  Move(0.02, 0.3, 0.0, 0.3);
  Move(0.02, 0.3, 1.0, 0.4);
  Move(0.32, 0.3, 1.0, 0.5);
  Move(0.32, 0.3, 0.0, 0.1);  // let go, 30 cm up
  ASSERT_EQ(state_->held_object(0), -1);
  Move(0.6, 0.0, 0.0, 0.3);   // the hand away, up and back
  int awake_falling = 0, asleep_at_rest = 0;
  for (int tick = 0; tick < 180; ++tick) {
    const long slept = state_->slept_steps();
    const double z = state_->ObjectPose(0).translation().z();
    Move(0.6, 0.0, 0.0, 1.0 / 90);
    const bool stepped = state_->slept_steps() == slept;
    const bool moved = std::abs(state_->ObjectPose(0).translation().z() - z) > 1e-6;
    EXPECT_TRUE(stepped || !moved) << "tick " << tick << ": the cube moved in a tick that slept";
    if (moved && stepped) ++awake_falling;
    if (!stepped) ++asleep_at_rest;
  }
  EXPECT_GT(awake_falling, 10) << "it fell and settled, stepped";
  EXPECT_GT(asleep_at_rest, 90) << "and then slept";
  EXPECT_NEAR(state_->ObjectPose(0).translation().z(), 0.0, 0.002) << "on the floor";
  EXPECT_EQ(Count(EventType::kDropped), 1);
}

TEST(RobotSimulationTest, ARobotComingCloseWakesWhatRestsAndPushesItAsAwake) {
  WorldModel w = Kitchen();
  w.objects.resize(1);  // the cup, on the floor in front of the robot, asleep until the base comes
  w.objects[0].X_WO_spawn = MakeTransformRpy(Eigen::Vector3d(1.0, 0, 0), Eigen::Vector3d::Zero());
  auto robot = ProjectPr2();
  Eigen::Vector3d end[2];
  long slept[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    SimOptions options;
    options.sleep = run == 0;
    auto model = SimModel::Create(w, robot, {}, options);
    ASSERT_TRUE(model.ok()) << model.error().message;
    WorldState sim(*model);
    const std::vector<double> q = robot->ZeroConfiguration();
    for (int i = 0; i < 90; ++i) sim.Step(1.0 / 90);
    for (double x = 0.0; x <= 0.9; x += 0.003) {  // at rest until the base comes close, then pushed
      sim.SetRobotTarget(Base(x, 0, 0), q);
      sim.Step(1.0 / 90);
    }
    for (int i = 0; i < 90; ++i) sim.Step(1.0 / 90);
    end[run] = sim.ObjectPose(0).translation();
    slept[run] = sim.slept_steps();
  }
  EXPECT_GT(slept[0], 0);
  EXPECT_EQ(slept[1], 0);
  EXPECT_GT(end[0].x(), 1.2) << "pushed along";
  // A push is sensitive: the cup 1e-8 m further at the start ends 3 mm elsewhere (awake both
  // times); at 0.9 m/s instead of 0.27 it can even tip over one way or the other.
  EXPECT_LT((end[0] - end[1]).norm(), 0.01) << end[0].transpose() << " asleep, " << end[1].transpose() << " awake";
}

// A robot link that stays where it is cannot start anything with a body at rest, however close:
// the base standing 1 cm from the drawer's handle sleeps while the head turns. Driving on into
// the handle wakes the drawer, as in ARobotComingCloseWakesWhatRestsAndPushesItAsAwake.
TEST(RobotSimulationTest, ALinkStandingStillBesideABodyAtRestSleeps) {
  WorldModel w = Kitchen();
  w.objects.clear();
  auto robot = ProjectPr2();
  auto sim = MakeWorld(w, robot);
  ASSERT_TRUE(sim);
  std::vector<double> q = Tucked(*robot);
  const int pan = *robot->FindDof("head_pan_joint");
  // The handle's front is at x 1.15 (its bar 0.64-0.66 m high, on the drawer's centre line y
  // -0.05); the base's box (0.668 m square, 0.656 m high) ends 1.1 cm before it.
  const double x = 1.15 - 0.668242216 / 2 - 0.011;
  sim->PlaceRobot(Base(x, -0.05, 0), q);
  for (int i = 0; i < 45; ++i) {
    sim->SetRobotTarget(Base(x, -0.05, 0), q);
    sim->Step(1.0 / 45);
  }
  const long before = sim->slept_steps(), all = sim->steps();
  for (int i = 0; i < 90; ++i) {
    q[pan] = 0.5 * std::sin(i / 15.0);
    sim->SetRobotTarget(Base(x, -0.05, 0), q);
    sim->Step(1.0 / 45);
  }
  EXPECT_GT(static_cast<double>(sim->slept_steps() - before) / static_cast<double>(sim->steps() - all), 0.9);
}

// Bounding boxes within the margin are not yet near: MuJoCo's narrow phase decides. The cup on
// the floor off the base's front corner, its bounding box 3.5 cm from the base's in x and in y
// but the cup itself 6.8 cm from the corner, sleeps while the base shuffles sideways (1 mm a
// tick, away and back); 2 cm from the corner it wakes.
TEST(RobotSimulationTest, ABodyNearOnlyByItsBoundingBoxSleeps) {
  auto robot = ProjectPr2();
  const std::vector<double> q = Tucked(*robot);
  const double corner = 0.668242216 / 2;  // the base's box, from its centre
  auto asleep_with_the_cup_at = [&](double d) {  // the cup's centre (d, d) from the base's front left corner
    WorldModel w = Kitchen();
    w.objects.resize(1);
    w.objects[0].X_WO_spawn = MakeTransformRpy(Eigen::Vector3d(0.4 + corner + d, corner + d, 0), Eigen::Vector3d::Zero());
    auto sim = MakeWorld(w, robot);
    EXPECT_TRUE(sim);
    if (!sim) return -1.0;
    sim->PlaceRobot(Base(0.4, 0, 0), q);
    for (int i = 0; i < 45; ++i) sim->Step(1.0 / 45);  // the cup settles
    const long slept = sim->slept_steps(), all = sim->steps();
    for (int i = 0; i < 80; ++i) {
      const int k = i % 20;
      sim->SetRobotTarget(Base(0.4, -0.001 * (k < 10 ? k : 20 - k), 0), q);
      sim->Step(1.0 / 45);
    }
    return static_cast<double>(sim->slept_steps() - slept) / static_cast<double>(sim->steps() - all);
  };
  EXPECT_GT(asleep_with_the_cup_at(0.044 + 0.035), 0.9);  // the cup's radius 4.4 cm
  EXPECT_EQ(asleep_with_the_cup_at(0.045), 1.0 / 80) << "1.8 cm: awake but in the first tick (the base still where it is)";
}

TEST(GripperSpecTest, AGripperNeedsTwoFingers) {
  const GraspWorld g = MakeGraspWorld();
  auto bad = SimModel::Create(g.world, g.robot, {{"mast", {g.lift}, {0.0}, {1.0}}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message, "gripper 'mast': its DOFs move 1 finger(s); a grasp needs two");
  auto wrong = SimModel::Create(g.world, g.robot, {{"hand", {99}, {0.0}, {1.0}}});
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.error().message, "gripper 'hand': DOF 99 is not in the robot");
  auto sizes = SimModel::Create(g.world, g.robot, {{"hand", {g.finger}, {0.0, 1.0}, {1.0}}});
  ASSERT_FALSE(sizes.ok());
  EXPECT_EQ(sizes.error().message, "gripper 'hand': expected as many open and closed values as DOFs (at least one)");
}

TEST(GripperSpecTest, AHandsFingersMeetAtItsPalm) {
  // TIAGo's Hey5 hand: thumb, index and middle finger each hang from links of their own
  // (abduction and "virtual" links that no gripper DOF moves); the palm is where they meet.
  // Without its meshes: its collisions are Collada, which MuJoCo reads only through a mesh
  // reader (the session's), and this test is about the hand's structure.
  const auto tiago = SharedRobot("tiago_dual", false);
  ASSERT_TRUE(tiago);
  GripperSpec hand{"right", {}, {}, {}};
  for (const char* joint : {"hand_right_thumb_flex_1_joint", "hand_right_index_flex_1_joint", "hand_right_middle_flex_1_joint"}) {
    auto dof = tiago->FindDof(joint);
    ASSERT_TRUE(dof) << joint;
    hand.dofs.push_back(*dof);
    hand.open.push_back(0.0);
    hand.closed.push_back(1.0);
  }
  auto model = SimModel::Create(Kitchen(), tiago, {hand});
  ASSERT_TRUE(model.ok()) << model.error().message;
  EXPECT_EQ(tiago->link((*model)->palm_link(0)).name, "hand_right_palm_link");
  // A parallel gripper's fingers hang from the palm itself: the PR2's is its palm link.
  const GraspWorld g = MakeGraspWorld();
  auto pinch = SimModel::Create(g.world, g.robot, {{"hand", {g.finger}, {0.0}, {1.0}}});
  ASSERT_TRUE(pinch.ok()) << pinch.error().message;
  EXPECT_EQ(g.robot->link((*pinch)->palm_link(0)).name, "palm");
}

}  // namespace
}  // namespace deimos::sim

namespace deimos::sim {
namespace {

// Generated kitchens (`deimos world generate`): deterministic for a seed, bad options a clear
// error, and valid by construction: each loads, its objects come to rest where they spawn on the
// source surface and nowhere else, its places lie on the target's top, and its drawers and doors
// (joints without <dynamics>) stay shut for 60 s with nothing touching them.
Result<WorldModel> Generated(std::uint64_t seed, const std::filesystem::path& root, GeneratedKitchen* made = nullptr) {
  KitchenOptions o;
  o.seed = seed;
  auto k = GenerateKitchen(o);
  if (!k.ok()) return k.error();
  if (made) *made = *k;
  const std::filesystem::path dir = root / ("kitchen_" + std::to_string(seed));
  if (Status s = WriteKitchen(*k, dir, deimos::testing::SourceDir() / "worlds/kitchen"); !s.ok()) return s.error();
  Diagnostics d;
  return LoadWorld(dir / k->world_file, {}, d);
}

TEST(KitchenGeneratorTest, TheSameSeedMakesTheSameKitchenAndBadOptionsAreClearErrors) {
  KitchenOptions o;
  o.seed = 17;
  auto a = GenerateKitchen(o), b = GenerateKitchen(o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->urdf, b->urdf);
  EXPECT_EQ(a->world_json, b->world_json);
  o.seed = 18;
  auto c = GenerateKitchen(o);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->urdf, c->urdf);
  KitchenOptions bad;
  bad.min_height = 1.1;
  auto e = GenerateKitchen(bad);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("--min-height and --max-height"), std::string::npos) << e.error().message;
  bad = {};
  bad.min_obstacles = 4;
  bad.max_obstacles = 2;
  e = GenerateKitchen(bad);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("--obstacles"), std::string::npos) << e.error().message;
}

// Heights the options narrow leave out the kinds that cannot stand in them: above 0.90 m no table
// (they stand at most 0.82 m), as the source, the target or any other piece.
TEST(KitchenGeneratorTest, NarrowHeightsLeaveOutWhatCannotStandInThem) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    KitchenOptions o;
    o.seed = seed;
    o.min_height = 0.90;
    auto k = GenerateKitchen(o);
    ASSERT_TRUE(k.ok()) << k.error().message;
    EXPECT_GE(k->source_height, 0.90);
    EXPECT_GE(k->target_height, 0.90);
    EXPECT_EQ(k->urdf.find("<link name=\"table"), std::string::npos) << "seed " << seed;
  }
}

TEST(KitchenGeneratorTest, ThirtyKitchensVaryAndTheirObjectsRestOnTheSourceSurface) {
  const std::filesystem::path root = deimos::testing::TempDir("kitchens");
  std::set<std::string> sources, targets;
  int obstacles = 0, sinks = 0, drawers = 0, doors = 0;
  double lowest = 10, highest = 0, widest_difference = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    GeneratedKitchen k;
    auto w = Generated(seed, root, &k);
    ASSERT_TRUE(w.ok()) << "seed " << seed << ": " << w.error().message;
    sources.insert(k.source_kind);
    targets.insert(k.target_kind);
    EXPECT_GE(k.obstacles, 1);
    EXPECT_LE(k.obstacles, 3);
    obstacles += k.obstacles, sinks += k.sinks, drawers += k.drawers, doors += k.doors;
    for (double h : {k.source_height, k.target_height}) lowest = std::min(lowest, h), highest = std::max(highest, h);
    EXPECT_LE(std::abs(k.source_height - k.target_height), 0.25 + 1e-9) << "seed " << seed;
    widest_difference = std::max(widest_difference, std::abs(k.source_height - k.target_height));
    ASSERT_TRUE(w->task);
    auto model = SimModel::Create(*w);
    ASSERT_TRUE(model.ok()) << "seed " << seed << ": " << model.error().message;
    WorldState state(*model);
    for (int i = 0; i < 180; ++i) state.Step(1.0 / 90);
    for (int o = 0; o < (*model)->num_objects(); ++o) {
      const Eigen::Vector3d p = state.ObjectPose(o).translation(), spawn = w->objects[o].X_WO_spawn.translation();
      EXPECT_LT((p.head<2>() - spawn.head<2>()).norm(), 0.01) << "seed " << seed << ", " << w->objects[o].name << " at " << p.transpose() << " from " << spawn.transpose();
      EXPECT_NEAR(p.z(), w->task->from.X_WF.translation().z(), 0.01) << "seed " << seed << ", " << w->objects[o].name;
      const auto [furniture, on_object] = state.support(o);
      ASSERT_GE(furniture, 0) << "seed " << seed << ", " << w->objects[o].name;
      EXPECT_EQ(w->furniture->link(furniture).name, w->task->from.link) << "seed " << seed << ", " << w->objects[o].name;
    }
    for (const Placement& place : w->task->places) {
      const Eigen::Vector3d p_F = w->task->to.X_WF.inverse() * w->task->X_WO(place).translation();
      EXPECT_GT(p_F.x(), 0.1) << "seed " << seed;
      EXPECT_LT(p_F.x(), w->task->to.depth - 0.1) << "seed " << seed;
      EXPECT_LT(std::abs(p_F.y()), w->task->to.width / 2 - 0.05) << "seed " << seed;
    }
  }
  // What kitchens vary in, over thirty of them.
  EXPECT_EQ(sources.size(), 4u) << "counters, islands, tables, shelves as the source";
  EXPECT_EQ(targets.size(), 4u);
  EXPECT_GT(sinks, 0);
  EXPECT_GT(drawers, 0);
  EXPECT_GT(doors, 0);
  EXPECT_LT(lowest, 0.76);
  EXPECT_GT(highest, 0.94);
  EXPECT_GT(widest_difference, 0.15);
  EXPECT_GT(obstacles, 40);
}

TEST(KitchenGeneratorTest, DrawersAndDoorsStayShutFor60Seconds) {
  const std::filesystem::path root = deimos::testing::TempDir("kitchens_at_rest");
  int joints = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    auto w = Generated(seed, root);
    ASSERT_TRUE(w.ok()) << w.error().message;
    SimOptions options;
    options.sleep = false;
    auto model = SimModel::Create(*w, nullptr, {}, options);
    ASSERT_TRUE(model.ok()) << model.error().message;
    WorldState state(*model);
    std::vector<double> q0, q;
    state.FurnitureConfiguration(q0);
    for (int i = 0; i < 60 * 90; ++i) state.Step(1.0 / 90);
    state.FurnitureConfiguration(q);
    for (int k = 0; k < w->furniture->num_dofs(); ++k) {
      const model::Joint& j = w->furniture->joint(w->furniture->dofs()[k].joint);
      EXPECT_FALSE(j.dynamics.given);
      EXPECT_LT(std::abs(q[k] - q0[k]), j.type == model::JointType::kPrismatic ? 1e-3 : 0.01) << "seed " << seed << ": " << j.name;
      ++joints;
    }
  }
  EXPECT_GT(joints, 5);
}

// The kinematic robot does not yield: an arm jumping onto a cup on the island and up again (as a
// reattached arm does) squeezes it out at whatever speed the solver finds. The speed is capped
// (SimOptions::max_object_speed; here 1 m/s, which the squeeze exceeds uncapped).
TEST(RobotSimulationTest, AnObjectSqueezedByTheRobotIsNotShotAway) {
  WorldModel w = Kitchen();
  w.objects.resize(1);  // the cup, on the island in front of the robot
  w.objects[0].X_WO_spawn = MakeTransformRpy(Eigen::Vector3d(-1.45, 0.19, 0.92), Eigen::Vector3d::Zero());
  auto robot = ProjectPr2();
  double top[2] = {0, 0};
  for (int capped = 0; capped < 2; ++capped) {
    SimOptions options;
    options.max_object_speed = capped ? 1.0 : 0.0;
    auto model = SimModel::Create(w, robot, {}, options);
    ASSERT_TRUE(model.ok()) << model.error().message;
    WorldState sim(*model);
    std::vector<double> q = robot->ZeroConfiguration();  // arms straight forward
    const std::optional<int> torso = robot->FindDof("torso_lift_joint");
    ASSERT_TRUE(torso);
    q[*torso] = 0.31;
    const RigidTransform X_WB = MakeTransformRpy(Eigen::Vector3d(-0.55, 0, 0), Eigen::Vector3d(0, 0, M_PI));
    sim.PlaceRobot(X_WB, q);
    for (int k = 0; k < 180; ++k) {
      q[*torso] = k % 2 ? 0.31 : 0.05;
      sim.SetRobotTarget(X_WB, q);
      sim.Step(1.0 / 90);
      top[capped] = std::max(top[capped], sim.ObjectSpeed(0));
    }
  }
  EXPECT_GT(top[0], 2.0) << "uncapped, the squeeze shoots the cup away";
  EXPECT_LE(top[1], 1.02) << "capped (within what the step's end moves the centre of mass by)";
}

// A physics step that diverges (here: physics steps of 0.2 s, the base jumping 0.6 m in each,
// the objects' speed not capped; capped at 6 m/s the same does not diverge) is one MuJoCo resets
// the whole world to its start in, clock and all. It is undone instead, reported, and the clock
// goes on: a recording never jumps back in time.
TEST(RobotSimulationTest, AStepThatDivergesIsUndoneAndTheClockGoesOn) {
  SimOptions options;
  options.mjcf.timestep = 0.2;
  options.max_object_speed = 0;
  // The world blowing up makes more contacts and constraints than the defaults hold: not this
  // test's point (the sizes it had before they were sized from the world).
  options.mjcf.max_contacts = 400;
  options.mjcf.max_constraints = 2000;
  auto robot = ProjectPr2();
  auto model = SimModel::Create(Kitchen(), robot, {}, options);
  ASSERT_TRUE(model.ok()) << model.error().message;
  WorldState sim(*model);
  const std::vector<double> q = robot->ZeroConfiguration();
  int recovered = 0;
  double t = sim.time();
  for (int k = 0; k < 50; ++k) {
    sim.SetRobotTarget(MakeTransformRpy(Eigen::Vector3d(0.3 + 0.6 * (k % 2), 0, 0), Eigen::Vector3d::Zero()), q);
    sim.Step(0.2);
    EXPECT_NEAR(sim.time() - t, 0.2, 1e-9) << "step " << k;
    t = sim.time();
    for (const Event& e : sim.events()) recovered += e.type == EventType::kPhysicsRecovered;
  }
  ASSERT_GE(recovered, 1) << "the set-up no longer diverges: this test shows nothing until it does again";
  const std::vector<std::string> warnings = sim.Warnings();
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings[0].find("physics_recovered"), std::string::npos) << warnings[0];
}

}  // namespace
}  // namespace deimos::sim
