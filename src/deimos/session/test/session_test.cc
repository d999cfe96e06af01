// Scripted episodes in the project's kitchen: a virtual person inside the PR2 (embody) in the
// physics kitchen (sim), tick by tick, as `deimos sim --script` runs them. These are the
// integration tests of issue 6: grasp, carry and place the cup, bowl and spoon, open the
// drawer by its handle, run the base into the island.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <nlohmann/json.hpp>

#include "deimos/common/testing.h"
#include "deimos/common/test_robots.h"
#include "deimos/session/test/kitchen.h"
#include "deimos/embody/script.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/session/catalog.h"
#include "deimos/session/session.h"
#include "deimos/sim/kitchen_generator.h"
#include "deimos/session/task_card.h"
#include "deimos/session/task_judge.h"
#include "deimos/session/demonstrations.h"
#include "deimos/embody/profile.h"
#include "deimos/common/testing_alloc.h"
#include "deimos/session/tick.h"
#include "deimos/session/recording.h"
#include "deimos/record/pick_and_place.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"

namespace deimos::session {
namespace {

using sim::EventType;

namespace fs = std::filesystem;

using testing::KitchenSession;
using testing::GeneratedKitchen;

// One episode, with what the tests look at recorded every tick.
struct Episode {
  std::unique_ptr<Session> session;
  std::vector<sim::Event> events;
  std::string log;  // every event, one line each (printed when a test fails)
  // While gripper g holds an object: the largest change of the object's pose in the palm
  // (from the simulated robot configuration by our own forward kinematics), m and rad.
  double drift_position = 0, drift_angle = 0;
  int held_ticks = 0;
  // How the fingers held it (the first tick held, and the deepest finger penetration over all).
  sim::WorldState::Grip grip;
  double grip_depth = 0;

  int Count(EventType type) const {
    return static_cast<int>(std::count_if(events.begin(), events.end(), [&](const sim::Event& e) { return e.type == type; }));
  }
  // The events about object `o` of the given types, in order.
  std::vector<sim::Event> Of(int o, std::initializer_list<EventType> types) const {
    std::vector<sim::Event> out;
    for (const auto& e : events) {
      if (e.object == o && std::find(types.begin(), types.end(), e.type) != types.end()) out.push_back(e);
    }
    return out;
  }
  std::string Furniture(int link) const {
    return link >= 0 ? session->sim_model().world().furniture->link(link).name : std::string("-");
  }
};

// Grippers in the profile's arm order.
constexpr int kRight = 0, kLeft = 1;

Episode RunScript(const std::string& script, int gripper = -1) {
  Episode e;
  e.session = KitchenSession();
  if (!e.session) return e;
  Session& s = *e.session;
  auto parsed = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts" / script,
                                   s.sim_model().world().X_WB_start);
  EXPECT_TRUE(parsed.ok()) << parsed.error().message;
  if (!parsed.ok()) return e;
  const model::RobotModel& robot = s.mapping().robot();
  kinematics::KinematicsData fk(robot);
  RigidTransform X_PO_first = RigidTransform::Identity();
  ScriptCommander commander(*parsed->op);
  Command command;
  std::vector<double> q_before;
  double t_before = 0;
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    // What the person commands the robot is what the real robot can do: no joint faster than
    // its URDF velocity limit, at any tick (after the first, which places the robot).
    const embody::BodyOutput& body = s.body();
    for (size_t i = 0; i < q_before.size(); ++i) {
      const model::Dof& d = robot.dofs()[i];
      const double v = robot.joint(d.joint).limits.velocity;
      double change = body.q[i] - q_before[i];
      if (d.type == model::JointType::kContinuous) change = std::remainder(change, 2 * std::numbers::pi);
      if (v > 0) {
        EXPECT_LE(std::abs(change), v * (body.time - t_before) + 1e-9)
            << script << ": " << d.name << " at " << body.time << " s moves faster than its URDF limit " << v;
      }
    }
    q_before = body.q;
    t_before = body.time;
    for (const auto& ev : s.world().events()) {
      e.events.push_back(ev);
      e.log += std::to_string(ev.time) + "  " + s.Describe(ev) + "\n";
    }
    if (gripper < 0 || s.world().held_object(gripper) < 0) continue;
    kinematics::ForwardKinematics(robot, fk, s.world().robot_q(), s.world().X_WB());
    const RigidTransform X_PO = fk.X_WL(s.sim_model().palm_link(gripper)).inverse() *
                                s.world().ObjectPose(s.world().held_object(gripper));
    const auto grip = s.world().GripOf(gripper);
    if (e.held_ticks++ == 0) {
      X_PO_first = X_PO;
      e.grip = grip;
    }
    e.grip_depth = std::max(e.grip_depth, grip.depth);
    e.drift_position = std::max(e.drift_position, (X_PO.translation() - X_PO_first.translation()).norm());
    e.drift_angle = std::max(e.drift_angle, Eigen::AngleAxisd(X_PO_first.linear().transpose() * X_PO.linear()).angle());
  }
  return e;
}

// Checks a pick-and-place episode: grasped once, carried without drift, support moving from
// the sink area to the island, standing upright at the place.
void ExpectPickAndPlace(const Episode& e, int object, int gripper, const Eigen::Vector2d& place, double max_closure) {
  ASSERT_TRUE(e.session);
  SCOPED_TRACE(e.log);
  const sim::WorldState& w = e.session->world();
  const auto grasps = e.Of(object, {EventType::kGraspBegin, EventType::kGraspEnd});
  ASSERT_EQ(grasps.size(), 2u);
  EXPECT_EQ(grasps[0].type, EventType::kGraspBegin);
  EXPECT_EQ(grasps[1].type, EventType::kGraspEnd);
  EXPECT_EQ(grasps[0].gripper, gripper);
  EXPECT_EQ(grasps[1].gripper, gripper);
  EXPECT_EQ(e.Count(EventType::kGraspBegin), 1) << "nothing else was grasped";
  EXPECT_EQ(e.Count(EventType::kDropped), 0);
  EXPECT_EQ(e.Count(EventType::kFellToFloor), 0);

  // Which surface holds it: the sink area until it is picked up, the island after it is put down.
  const auto supports = e.Of(object, {EventType::kSupportBegin, EventType::kSupportEnd});
  ASSERT_EQ(supports.size(), 3u);
  EXPECT_EQ(supports[0].type, EventType::kSupportBegin);
  EXPECT_EQ(e.Furniture(supports[0].furniture_link), "sink_area");
  EXPECT_EQ(supports[1].type, EventType::kSupportEnd);
  EXPECT_EQ(e.Furniture(supports[1].furniture_link), "sink_area");
  EXPECT_NEAR(supports[1].time, grasps[0].time, 0.05) << "it leaves the counter when it is grasped";
  EXPECT_EQ(supports[2].type, EventType::kSupportBegin);
  EXPECT_EQ(e.Furniture(supports[2].furniture_link), "island");
  EXPECT_GE(supports[2].time, grasps[1].time);
  EXPECT_LT(supports[2].time, grasps[1].time + 0.5) << "put down, not dropped";

  // Held exactly: the object's pose in the palm did not change while carried (several metres,
  // a half turn).
  EXPECT_GT(e.held_ticks, 300);
  EXPECT_LT(e.drift_position, 1e-6);
  EXPECT_LT(e.drift_angle, 1e-6);
  // The fingers stopped at the object (the trigger was squeezed fully): both touch it, neither
  // goes into it more than the soft contact of the first finger pushing it (at most 2.5 mm: the
  // project PR2's box fingers are fatter than the real ones and meet the cup's faceted ring at an
  // angle; not stopping gives 10 mm).
  EXPECT_EQ(e.grip.fingers_touching, 2);
  EXPECT_LT(e.grip_depth, 0.0025);
  EXPECT_LT(e.grip.closure, max_closure);
  EXPECT_EQ(w.held_object(gripper), -1);

  // Where it was put: on the island top (0.92 m), upright, at rest, near the planned place.
  const RigidTransform X = w.ObjectPose(object);
  EXPECT_NEAR(X.translation().z(), 0.92, 0.003);
  EXPECT_GT((X.linear() * Eigen::Vector3d::UnitZ()).z(), std::cos(3 * M_PI / 180)) << "upright";
  EXPECT_LT((X.translation().head<2>() - place).norm(), 0.03);
  EXPECT_LT(w.ObjectSpeed(object), 1e-3);
  EXPECT_EQ(e.Furniture(w.support(object).first), "island");
}

TEST(EpisodeTest, CupFromTheSinkAreaToTheIslandWithTheRightArm) {
  const Episode e = RunScript("cup_to_island.json", kRight);
  // Held by its rim: the cup's wall is 4 mm thick.
  ExpectPickAndPlace(e, 0, kRight, Eigen::Vector2d(-1.302, 0.0), 0.97);
  // The other objects stayed where they were.
  for (int o : {1, 2}) EXPECT_EQ(e.Of(o, {EventType::kSupportBegin, EventType::kSupportEnd}).size(), 1u);
}

// The task judged from the simulation (what eval and a task game read): the cup the person put
// on the island is placed; the bowl and the spoon, still on the counter, are not.
TEST(TaskJudgeTest, TheCupPutOnItsPlaceIsPlacedAndWhatStayedOnTheCounterIsNot) {
  const Episode e = RunScript("cup_to_island.json", kRight);
  ASSERT_TRUE(e.session);
  const std::vector<PlacementVerdict> verdicts = JudgeTask(*e.session);
  ASSERT_EQ(verdicts.size(), 3u);
  for (const PlacementVerdict& v : verdicts) {
    SCOPED_TRACE(v.object);
    if (v.object == "cup") {
      EXPECT_TRUE(v.placed) << v.reason;
      EXPECT_LT(v.distance, 0.03);
      EXPECT_LT(v.tilt, 3 * M_PI / 180);
    } else {
      EXPECT_FALSE(v.placed);
      EXPECT_EQ(v.reason, "placed_out_of_place");
      EXPECT_GT(v.distance, 2.0) << "still at the sink area";
    }
  }
}

// A task game's attempt followed tick by tick: "put the cup on the island" is done when the
// simulation says the cup is placed (after the person let go and stepped away), not before; the
// whole breakfast is not done while the bowl and the spoon are still on the counter.
TEST(TaskJudgeTest, AnAttemptIsDoneWhenTheSimulationSaysSo) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  Session& s = *session;
  auto parsed = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_to_island.json",
                                   s.sim_model().world().X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  TaskProgress cup({"cup"}), breakfast;
  ScriptCommander commander(*parsed->op);
  Command command;
  double released = -1, done = -1;
  cup.Start(s);
  breakfast.Start(s);
  EXPECT_EQ(breakfast.objects(), (std::vector<std::string>{"bowl", "cup", "spoon"}));
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    for (const auto& e : s.world().events()) {
      if (e.type == EventType::kGraspEnd) released = e.time;
    }
    if (cup.Update(s)) done = s.world().time();
    EXPECT_FALSE(breakfast.Update(s));
  }
  ASSERT_GT(released, 0);
  ASSERT_GT(done, 0) << cup.ScoreJson(s);
  EXPECT_GT(done, released) << "not while it was held";
  EXPECT_TRUE(cup.done());
  EXPECT_NEAR(cup.elapsed(s), done, 1.0 / 90 + 1e-9) << "the time it took, frozen when done";
  EXPECT_FALSE(breakfast.done());
  EXPECT_EQ(breakfast.placed(), (std::vector<bool>{false, true, false}));
  const auto score = nlohmann::json::parse(cup.ScoreJson(s));
  EXPECT_EQ(score["task"], "breakfast");
  EXPECT_EQ(score["placed"], 1);
  EXPECT_EQ(score["of"], 1);
  EXPECT_EQ(score["drops"], 0);
  EXPECT_EQ(score["detaches"].get<int>(), cup.detaches());
}

// "Open the drawer": a goal on a furniture joint, done when the drawer is open far enough, still,
// and let go of; the scripted person opening it does it.
TEST(TaskJudgeTest, TheDrawerIsOpenWhenTheSimulationSaysSo) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  Session& s = *session;
  auto card = LoadTaskCard(deimos::testing::SourceDir() / "worlds/kitchen/tasks/open_drawer.json", s.sim_model().world());
  ASSERT_TRUE(card.ok()) << card.error().message;
  ASSERT_EQ(card->joints.size(), 1u);
  EXPECT_TRUE(card->objects.empty());
  auto parsed = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/open_drawer.json",
                                   s.sim_model().world().X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  TaskProgress drawer = TaskProgress::Of(*card), cup({"cup"});
  drawer.Start(s);
  cup.Start(s);
  EXPECT_EQ(drawer.objects(), (std::vector<std::string>{"drawer_joint"}));
  ScriptCommander commander(*parsed->op);
  Command command;
  double done = -1;
  std::vector<double> q;
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    if (drawer.Update(s)) {
      done = s.world().time();
      s.world().FurnitureConfiguration(q);
      EXPECT_GE(q[0], 0.2) << "open far enough";
      EXPECT_LT(s.world().held_furniture(0) + s.world().held_furniture(1), -1) << "let go of";
    }
    EXPECT_FALSE(cup.Update(s));
  }
  s.world().FurnitureConfiguration(q);
  ASSERT_GT(done, 0) << "drawer at " << q[0] << " m: " << drawer.ScoreJson(s);
  EXPECT_EQ(nlohmann::json::parse(drawer.ScoreJson(s))["placed"], 1);
}

// A drawer held by the simulation's own defaults (its <dynamics> taken out of a copy of the
// kitchen: 1 N of dry friction, damping 2) still opens when the scripted person pulls its handle,
// stays open once let go of, and the card is done.
TEST(TaskJudgeTest, ADrawerHeldByTheDefaultsStillOpensWhenPulled) {
  const fs::path dir = deimos::testing::TempDir("drawer_defaults");
  fs::copy(deimos::testing::SourceDir() / "worlds/kitchen", dir / "kitchen", fs::copy_options::recursive);
  const fs::path urdf = dir / "kitchen/kitchen.urdf";
  std::string text;
  {
    std::ifstream in(urdf);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string dynamics = "<dynamics damping=\"5\" friction=\"0.5\"/>";
  ASSERT_NE(text.find(dynamics), std::string::npos);
  text.erase(text.find(dynamics), dynamics.size());
  std::ofstream(urdf) << text;
  Diagnostics d;
  const fs::path src = deimos::testing::SourceDir();
  auto made = Session::Load(src / "robots/pr2/pr2.urdf", src / "profiles/pr2.json", dir / "kitchen/kitchen.json", {}, d);
  ASSERT_TRUE(made.ok()) << made.error().message;
  Session& s = **made;
  const model::RobotModel& furniture = *s.sim_model().world().furniture;
  EXPECT_FALSE(furniture.joint(*furniture.FindJoint("drawer_joint")).dynamics.given);
  auto card = LoadTaskCard(dir / "kitchen/tasks/open_drawer.json", s.sim_model().world());
  ASSERT_TRUE(card.ok()) << card.error().message;
  auto parsed = embody::LoadScript(dir / "kitchen/scripts/open_drawer.json", s.sim_model().world().X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  TaskProgress drawer = TaskProgress::Of(*card);
  drawer.Start(s);
  ScriptCommander commander(*parsed->op);
  Command command;
  double done = -1;
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    if (drawer.Update(s) && done < 0) done = s.world().time();
  }
  std::vector<double> q;
  s.world().FurnitureConfiguration(q);
  EXPECT_GT(done, 0) << "drawer at " << q[0] << " m: " << drawer.ScoreJson(s);
  EXPECT_GE(q[0], 0.2) << "open, and still open once let go of";
}

// "Put the cup in the drawer": a place on a surface that moves. The cup's place is in the
// drawer's frame, so it slides out with the drawer and is judged where the drawer is now; the
// card is done when the cup stands in the drawer and the drawer is shut again, let go of.
TEST(TaskJudgeTest, TheCupIsInTheDrawerWhenTheSimulationSaysSo) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  Session& s = *session;
  const sim::WorldModel& world = s.sim_model().world();
  auto card = LoadTaskCard(deimos::testing::SourceDir() / "worlds/kitchen/tasks/cup_in_drawer.json", world);
  ASSERT_TRUE(card.ok()) << card.error().message;
  ASSERT_EQ(card->places.size(), 1u);
  ASSERT_EQ(card->joints.size(), 1u);
  EXPECT_TRUE(card->objects.empty()) << "no place of the world's task";
  const LinkPlace& place = card->places[0];
  EXPECT_EQ(place.object, "cup");
  EXPECT_EQ(world.furniture->link(place.link_index).name, "drawer");
  auto parsed = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_in_drawer.json", world.X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  TaskProgress drawer = TaskProgress::Of(*card), island({"cup"});
  drawer.Start(s);
  island.Start(s);
  EXPECT_EQ(drawer.objects(), (std::vector<std::string>{"cup", "drawer_joint"}));
  const Eigen::Vector3d closed_place = PlaceInWorld(s, place).translation();
  ScriptCommander commander(*parsed->op);
  Command command;
  std::vector<double> q;
  double put_in = -1, done = -1;
  Eigen::Vector3d open_place = Eigen::Vector3d::Zero();
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    const bool now_done = drawer.Update(s);
    s.world().FurnitureConfiguration(q);
    // The cup is put in while the drawer is open: that place is judged (placed), the drawer not yet.
    if (put_in < 0 && drawer.placed()[0]) {
      put_in = s.world().time();
      open_place = PlaceInWorld(s, place).translation();
      EXPECT_GT(q[0], 0.3) << "the drawer is open";
      EXPECT_FALSE(drawer.placed()[1]) << "the drawer is not shut yet";
      EXPECT_EQ(s.world().support(world.FindObject("cup")).first, place.link_index);
      // The place moved with the drawer: out by as far as it is open.
      EXPECT_NEAR((open_place - closed_place).x(), -q[0], 1e-9);
      EXPECT_NEAR((open_place - closed_place).head<2>().y(), 0, 1e-9);
    }
    if (now_done) {
      done = s.world().time();
      EXPECT_LE(q[0], 0.02) << "shut";
      EXPECT_LT(s.world().held_furniture(0) + s.world().held_furniture(1), -1) << "let go of";
    }
    EXPECT_FALSE(island.Update(s));
  }
  ASSERT_GT(put_in, 0) << "the cup never stood in the drawer: " << drawer.ScoreJson(s);
  ASSERT_GT(done, put_in) << "drawer at " << q[0] << " m: " << drawer.ScoreJson(s);
  // At the end the cup is still in its place, judged where the shut drawer has it; a place fixed
  // in the world where the cup was put in would say it is 0.3 m out of place.
  const PlacementVerdict v = JudgePlacement(s, place);
  EXPECT_TRUE(v.placed) << v.reason;
  EXPECT_LT(v.distance, place.within);
  EXPECT_GT((v.end - open_place).head<2>().norm(), 0.25);
  const auto score = nlohmann::json::parse(drawer.ScoreJson(s));
  EXPECT_EQ(score["placed"], 2);
  EXPECT_EQ(score["of"], 2);
  EXPECT_EQ(score["drops"], 0);
  // The breakfast's island place for the cup is not done by this.
  EXPECT_EQ(JudgeTask(s)[1].reason, "placed_out_of_place");
}

// The base that knocks the open drawer's handle touches it for two physics steps inside one tick
// and sends the drawer shut; that is a collision event, though the tick ends with nothing
// touching (found writing cup_in_drawer.json: the walk sideways, the base turned 32 degrees
// after the person's look, closed the drawer and no event said why).
TEST(EpisodeTest, AKnockOnTheDrawerInsideATickIsACollision) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  Session& s = *session;
  auto parsed = embody::ParseScript(R"({"person": {"height": 1.75, "seed": 5}, "steps": [
      {"do": "walk_to", "xy": [0.7, 0.14], "yaw": 0},
      {"do": "look_at", "xyz": [1.16, -0.05, 0.65]},
      {"do": "reach", "hand": "right", "xyz": [1.06, -0.05, 0.65], "rpy": [1.5708, 0, 0], "duration": 1.5},
      {"do": "reach", "hand": "right", "xyz": [1.16, -0.05, 0.65], "rpy": [1.5708, 0, 0], "duration": 0.8},
      {"do": "squeeze", "hand": "right", "trigger": 1.0, "duration": 0.5},
      {"do": "walk_to", "xy": [0.35, 0.14], "yaw": 0},
      {"do": "squeeze", "hand": "right", "trigger": 0.0, "duration": 0.4},
      {"do": "reach", "hand": "right", "xyz": [0.7, -0.1, 0.75], "rpy": [1.5708, 0, 0], "duration": 0.8},
      {"do": "rest", "hand": "right"},
      {"do": "walk_to", "xy": [0.35, -0.83], "yaw": 0}
  ]})", "kick.json", s.sim_model().world().X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  ScriptCommander commander(*parsed->op);
  Command command;
  std::vector<double> q;
  double opened = 0, knocked = -1;
  const int handle = s.sim_model().world().furniture->FindLink("drawer_handle").value();
  const int base = s.mapping().robot().FindLink("base_link").value();
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    s.world().FurnitureConfiguration(q);
    opened = std::max(opened, q[0]);
    for (const auto& e : s.world().events()) {
      if (e.type == EventType::kCollisionBegin && e.furniture_link == handle && e.robot_link == base && knocked < 0) knocked = e.time;
    }
  }
  EXPECT_GT(opened, 0.3);
  EXPECT_LT(q[0], 0.1) << "the knock sent the drawer shut";
  EXPECT_GT(knocked, 5.0) << "and it is a collision of the base with the handle";
}

// Task cards: the kitchen's own load; a bad one is an error naming the file and the field.
TEST(TaskCardTest, TheKitchensCardsLoadAndBadOnesNameTheirField) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  const sim::WorldModel& world = session->sim_model().world();
  const fs::path tasks = deimos::testing::SourceDir() / "worlds/kitchen/tasks";
  auto breakfast = LoadTaskCard(tasks / "breakfast.json", world);
  ASSERT_TRUE(breakfast.ok()) << breakfast.error().message;
  EXPECT_EQ(breakfast->name, "breakfast");
  EXPECT_EQ(breakfast->title, "Set the breakfast table");
  EXPECT_EQ(breakfast->objects, (std::vector<std::string>{"bowl", "cup", "spoon"}));
  auto in_drawer = LoadTaskCard(tasks / "cup_in_drawer.json", world);
  ASSERT_TRUE(in_drawer.ok()) << in_drawer.error().message;
  ASSERT_EQ(in_drawer->places.size(), 1u);
  EXPECT_EQ(in_drawer->places[0].link, "drawer");
  EXPECT_NEAR(in_drawer->places[0].X_LO.translation().x(), -0.15, 1e-12);
  EXPECT_DOUBLE_EQ(in_drawer->places[0].within, 0.15);
  EXPECT_TRUE(in_drawer->places[0].upright);
  auto cup = LoadTaskCard(tasks / "cup_to_island.json", world);
  ASSERT_TRUE(cup.ok()) << cup.error().message;
  EXPECT_EQ(cup->objects, (std::vector<std::string>{"cup"}));
  // In the task's order, whatever the card's.
  auto reordered = ParseTaskCard(R"({"name": "two", "objects": ["spoon", "bowl"]})", "two.json", world);
  ASSERT_TRUE(reordered.ok()) << reordered.error().message;
  EXPECT_EQ(reordered->objects, (std::vector<std::string>{"bowl", "spoon"}));
  EXPECT_EQ(reordered->title, "two");
  const std::pair<const char*, const char*> bad[] = {
      {"[1, 2]", "bad.json: expected a JSON object"},
      {"{\"name\": ", "bad.json: not valid JSON"},
      {R"({"objects": ["cup"]})", "bad.json: name: expected a non-empty string"},
      {R"({"name": "x", "objects": []})", "bad.json: objects: expected a non-empty list of the world's task places (bowl, cup, spoon)"},
      {R"({"name": "x", "objects": ["cup", "mug"]})", "bad.json: objects[1]: 'mug' is not a place of the world's task (bowl, cup, spoon)"},
      {R"({"name": "x", "objects": ["cup", "cup"]})", "bad.json: objects[1]: 'cup' twice"},
      {R"({"name": "x", "objects": ["cup"], "title": 3})", "bad.json: title: expected a string"},
      {R"({"name": "x", "objects": ["cup"], "goal": "drawer"})", "bad.json: goal: not a task card field"},
      {R"({"name": "x", "joints": [{"joint": "door", "at_least": 0.2}]})",
       "bad.json: joints[0].joint: 'door' is not a moving joint of the furniture (drawer_joint)"},
      {R"({"name": "x", "joints": [{"joint": "drawer_joint"}]})", "bad.json: joints[0]: expected a bound"},
      {R"({"name": "x", "joints": [{"joint": "drawer_joint", "at_least": "far"}]})", "bad.json: joints[0].at_least: expected a number"},
      {R"({"name": "x", "joints": [{"joint": "drawer_joint", "at_least": 0.3, "at_most": 0.1}]})", "bad.json: joints[0]: at_least is above"},
      {R"({"name": "x", "places": [{"object": "mug", "link": "drawer", "xyz": [0, 0, 0]}]})",
       "bad.json: places[0].object: 'mug' is not an object of the world (cup, bowl, spoon)"},
      {R"({"name": "x", "places": [{"object": "cup", "link": "shelf", "xyz": [0, 0, 0]}]})",
       "bad.json: places[0].link: 'shelf' is not a link of the furniture (room, sink_area, drawer, drawer_handle, island"},
      {R"({"name": "x", "places": [{"object": "cup", "link": "drawer", "xyz": [0, 0]}]})", "bad.json: places[0].xyz: expected [x, y, z]"},
      {R"({"name": "x", "places": [{"object": "cup", "link": "drawer", "xyz": [0, 0, 0], "within": 0}]})",
       "bad.json: places[0].within: expected a distance > 0"},
      {R"({"name": "x", "places": [{"object": "cup", "link": "drawer", "xyz": [0, 0, 0], "height": 1}]})",
       "bad.json: places[0].height: not a field of a place"},
      {R"({"name": "x", "places": [{"object": "cup", "link": "drawer", "xyz": [0, 0, 0]}, {"object": "cup", "link": "island", "xyz": [0, 0, 0]}]})",
       "bad.json: places[1].object: 'cup' twice"},
      {R"({"name": "x", "objects": ["cup"], "places": [{"object": "cup", "link": "drawer", "xyz": [0, 0, 0]}]})",
       "bad.json: objects[0]: 'cup' has a place in `places` too"},
      {R"({"name": "x", "places": {"object": "cup"}})", "bad.json: places: expected a list"},
  };
  for (const auto& [text, error] : bad) {
    auto card = ParseTaskCard(text, "bad.json", world);
    ASSERT_FALSE(card.ok()) << text;
    EXPECT_NE(card.error().message.find(error), std::string::npos) << card.error().message;
  }
  EXPECT_FALSE(LoadTaskCard(tasks / "no_such_card.json", world).ok());
  // The whole task, the server's default.
  EXPECT_EQ(WholeTask(world).objects, (std::vector<std::string>{"bowl", "cup", "spoon"}));
}

TEST(EpisodeTest, BowlToTheIslandWithTheLeftArm) {
  const Episode e = RunScript("bowl_to_island.json", kLeft);
  // By its rim, 6 mm.
  ExpectPickAndPlace(e, 1, kLeft, Eigen::Vector2d(-1.30, -0.35), 0.96);
}

TEST(EpisodeTest, TheThinSpoonFromTheCounterWithTheLeftArm) {
  const Episode e = RunScript("spoon_to_island.json", kLeft);
  // Across its handle, 12 mm wide and 4 mm thick, lying flat on the counter.
  ExpectPickAndPlace(e, 2, kLeft, Eigen::Vector2d(-1.30, -0.53), 0.9);
}

// Every object with the other arm too.
TEST(EpisodeTest, CupWithTheLeftArm) {
  const Episode e = RunScript("cup_to_island_left.json", kLeft);
  ExpectPickAndPlace(e, 0, kLeft, Eigen::Vector2d(-1.302, 0.0), 0.97);
}

// The mapping is told what there is to grasp: reaching for the cup, the right arm is near an
// object (and must truly be on the hand); carrying it away from the counter it is not.
TEST(EpisodeTest, TheSessionTellsTheMappingWhatThereIsToGrasp) {
  std::unique_ptr<Session> session = KitchenSession();
  ASSERT_TRUE(session);
  Session& s = *session;
  auto parsed = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_to_island.json",
                                   s.sim_model().world().X_WB_start);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  ScriptCommander commander(*parsed->op);
  Command command;
  bool near_at_grasp = false, grasped = false, far_while_carried = false;
  while (!commander.done()) {
    commander.Next(s, command);
    RunTick(s, command);
    const embody::ArmOutput& right = s.body().arms[kRight];
    for (const auto& e : s.world().events()) {
      if (e.type == EventType::kGraspBegin && e.gripper == kRight) {
        near_at_grasp = right.near_object;
        grasped = true;
      }
    }
    // Carried, in the middle of the kitchen: 1 m from the counter and from the island's place.
    if (grasped && s.world().held_object(kRight) >= 0 && std::abs(right.X_WC_target.translation().x()) < 0.2) {
      far_while_carried = far_while_carried || !right.near_object;
    }
  }
  EXPECT_TRUE(grasped);
  EXPECT_TRUE(near_at_grasp) << "at the grasp the hand is at the cup";
  EXPECT_TRUE(far_while_carried) << "the held cup is no point of interest, and nothing else is near";
}

TEST(EpisodeTest, BowlWithTheRightArm) {
  const Episode e = RunScript("bowl_to_island_right.json", kRight);
  ExpectPickAndPlace(e, 1, kRight, Eigen::Vector2d(-1.30, -0.35), 0.96);
}

TEST(EpisodeTest, SpoonWithTheRightArm) {
  const Episode e = RunScript("spoon_to_island_right.json", kRight);
  ExpectPickAndPlace(e, 2, kRight, Eigen::Vector2d(-1.30, -0.53), 0.9);
}

TEST(EpisodeTest, TheDrawerOpensByItsHandle) {
  const Episode e = RunScript("open_drawer.json");
  ASSERT_TRUE(e.session);
  SCOPED_TRACE(e.log);
  std::vector<sim::Event> grasps;
  for (const auto& ev : e.events) {
    if (ev.type == EventType::kGraspBegin || ev.type == EventType::kGraspEnd) grasps.push_back(ev);
  }
  ASSERT_EQ(grasps.size(), 2u) << "one grasp of the handle, released once";
  EXPECT_EQ(grasps[0].type, EventType::kGraspBegin);
  EXPECT_EQ(e.Furniture(grasps[0].furniture_link), "drawer_handle");
  EXPECT_EQ(grasps[0].gripper, kRight);
  EXPECT_EQ(grasps[1].type, EventType::kGraspEnd);
  // The person stepped back 0.30 m holding the handle: the drawer followed.
  EXPECT_NEAR(e.session->world().JointPosition("drawer_joint"), 0.30, 0.02);
  for (const auto& ev : e.events) {
    if (ev.type == EventType::kCollisionBegin && ev.time > grasps[0].time && ev.time < grasps[1].time) {
      EXPECT_NE(e.Furniture(ev.furniture_link), "drawer_handle") << "touching the handle it holds is not a collision";
      EXPECT_NE(e.Furniture(ev.furniture_link), "drawer") << "nor the drawer it is fixed to";
    }
  }
}

TEST(EpisodeTest, WalkingBackwardsIntoTheIslandIsACollisionOfTheBase) {
  const Episode e = RunScript("base_into_island.json");
  ASSERT_TRUE(e.session);
  SCOPED_TRACE(e.log);
  const model::RobotModel& robot = e.session->mapping().robot();
  int begins = 0, ends = 0;
  double depth = 0;
  for (const auto& ev : e.events) {
    if (ev.type != EventType::kCollisionBegin && ev.type != EventType::kCollisionEnd) continue;
    EXPECT_EQ(e.Furniture(ev.furniture_link), "island");
    if (robot.link(ev.robot_link).name != "base_link") continue;
    begins += ev.type == EventType::kCollisionBegin;
    ends += ev.type == EventType::kCollisionEnd;
    depth = std::max(depth, ev.value);
  }
  EXPECT_EQ(begins, 1) << "the base ran into the island once";
  EXPECT_EQ(ends, 1) << "and came out";
  EXPECT_GE(depth, 0.0);
}

TEST(EpisodeTest, TheSameScriptGivesTheSameEpisode) {
  const Episode a = RunScript("cup_to_island.json");
  const Episode b = RunScript("cup_to_island.json");
  ASSERT_TRUE(a.session && b.session);
  EXPECT_EQ(a.log, b.log);
  for (int o = 0; o < 3; ++o) {
    EXPECT_EQ(a.session->world().ObjectPose(o).matrix(), b.session->world().ObjectPose(o).matrix());
  }
}

TEST(ScriptTest, BadScriptsGiveClearErrors) {
  auto error = [](const std::string& json) {
    auto s = embody::ParseScript(json, "s.json", RigidTransform::Identity());
    EXPECT_FALSE(s.ok());
    return s.ok() ? std::string() : s.error().message;
  };
  EXPECT_EQ(error("{}"), "s.json: steps: expected an array of activities");
  EXPECT_EQ(error(R"({"steps": [{"do": "reach", "hand": "middle", "xyz": [1, 2, 3]}]})"),
            "s.json: steps[0].hand: expected \"left\" or \"right\"");
  EXPECT_EQ(error(R"({"steps": [{"do": "wait"}, {"do": "reach", "hand": "left", "xyz": [1, 2]}]})"),
            "s.json: steps[1].xyz: expected 3 numbers");
  EXPECT_EQ(error(R"({"steps": [{"do": "squeeze", "hand": "left", "trigger": 2}]})"),
            "s.json: steps[0].trigger: expected 0 .. 1, got 2");
  EXPECT_EQ(error(R"({"steps": [{"do": "fly"}]})").rfind("s.json: steps[0].do: unknown activity 'fly'", 0), 0u);
  EXPECT_EQ(error(R"({"person": {"height": 5}, "steps": []})"), "s.json: person.height: expected 1 .. 2.3, got 5");
  EXPECT_EQ(error("[").rfind("s.json: not valid JSON", 0), 0u);
  // A name or a button of the wrong type used to throw out of the parser (nlohmann's type_error).
  EXPECT_EQ(error(R"({"name": 5, "steps": []})"), "s.json: name: expected a string");
  EXPECT_EQ(error(R"({"steps": [{"do": "press", "hand": "left", "button": 1}]})"),
            "s.json: steps[0].button: expected \"a\" (push out) or \"b\" (pull back)");
}

TEST(ScriptTest, WorldCoordinatesBecomeStageCoordinates) {
  // The stage (the person's room) starts where the robot does; a script speaks of the world.
  const RigidTransform X_WS = MakeTransformRpy(Eigen::Vector3d(0.4, 0.1, 0), Eigen::Vector3d(0, 0, 0.5));
  auto s = embody::ParseScript(R"({"steps": [{"do": "reach", "hand": "right", "xyz": [1.2, -0.3, 1.0], "duration": 0.1}]})",
                               "s.json", X_WS);
  ASSERT_TRUE(s.ok());
  embody::OperatorInput in;
  while (!s->op->done()) in = s->op->Next();
  EXPECT_LT(((X_WS * in.hands[1].X_SG).translation() - Eigen::Vector3d(1.2, -0.3, 1.0)).norm(), 0.005);
}

// A walk takes the duration the script gives it (a slow push of a drawer), else the distance at
// the person's walking speed; it goes the same way either way.
TEST(ScriptTest, AWalkTakesTheDurationItIsGiven) {
  auto ticks = [](const std::string& step) {
    auto s = embody::ParseScript(R"({"person": {"walking_speed": 1.0}, "steps": [)" + step + "]}", "s.json", RigidTransform::Identity());
    EXPECT_TRUE(s.ok()) << s.error().message;
    int n = 0;
    embody::OperatorInput in;
    while (s.ok() && !s->op->done()) {
      in = s->op->Next();
      ++n;
    }
    return std::pair{n, in.X_SH.translation().x()};
  };
  const auto [brisk, brisk_x] = ticks(R"({"do": "walk_to", "xy": [0.5, 0], "yaw": 0})");
  const auto [slow, slow_x] = ticks(R"({"do": "walk_to", "xy": [0.5, 0], "yaw": 0, "duration": 2.0})");
  EXPECT_NEAR(brisk, 0.5 * 90, 2) << "0.5 m at 1 m/s";
  EXPECT_NEAR(slow, 2.0 * 90, 2);
  EXPECT_NEAR(brisk_x, slow_x, 0.005) << "to the same place (the head sways a little)";
}

}  // namespace
}  // namespace deimos::session
namespace deimos::session {
namespace {

// A robot's collision meshes are the simulation's: TIAGo dual's STL files by path, its Collada
// ones (torso, arms) read by assimp and given to MuJoCo as their vertices. Without its package
// the meshes are left out, and each is a warning naming the file (never a silent robot that
// passes through the furniture).
TEST(SessionLoadTest, TheRobotsCollisionMeshesAreTheSimulations) {
  const auto shared = deimos::testing::SharedDir();
  const auto source = deimos::testing::SourceDir();
  const fs::path tiago = shared / deimos::testing::kSharedRobots[5].path;
  Diagnostics d;
  auto s = Session::Load(tiago, source / "profiles/tiago_dual.json", source / "worlds/kitchen/kitchen.json",
                         {shared / "robots"}, d);
  ASSERT_TRUE(s.ok()) << s.error().message << d.Format();
  const std::string& mjcf = (*s)->sim_model().mjcf();
  EXPECT_NE(mjcf.find(".stl\" scale="), std::string::npos);
  EXPECT_NE(mjcf.find("<mesh name=\"mesh"), std::string::npos);
  EXPECT_NE(mjcf.find("\" vertex=\""), std::string::npos) << "the Collada meshes as vertices";
  EXPECT_NE(mjcf.find("<geom name=\"robot/torso_lift_link/1\" class=\"robot\" type=\"mesh\""), std::string::npos);
  EXPECT_EQ(d.Format().find("not found"), std::string::npos) << d.Format();

  Diagnostics bare;
  s = Session::Load(tiago, source / "profiles/tiago_dual.json", source / "worlds/kitchen/kitchen.json", {}, bare);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_NE(bare.Format().find("link 'torso_lift_link': 'package://example-robot-data/robots/tiago_description/meshes/"
                               "torso/torso_lift_collision_core.dae' not found"),
            std::string::npos)
      << bare.Format();
  EXPECT_EQ((*s)->sim_model().mjcf().find("type=\"mesh\""), std::string::npos);
}

// TIAGo's Hey5 is a hand: it holds what its palm and one of its fingers squeeze. Inside TIAGo
// the scripted person takes the cup round its side, the palm on it and the fingers round it, and
// puts it on the island. The safety boxes round the hands (20 x 11.5 x 18 cm, for planners) are
// the profile's envelopes, left out of the simulation: with them no finger ever touched the cup.
TEST(SessionLoadTest, InsideTiagoAPersonTakesTheCupWithItsHand) {
  const auto shared = deimos::testing::SharedDir();
  const auto source = deimos::testing::SourceDir();
  Diagnostics d;
  model::UrdfLoadOptions load;
  load.package_path = {shared / "robots"};
  auto robot = model::LoadUrdfFile(shared / deimos::testing::kSharedRobots[5].path, load, d);
  ASSERT_TRUE(robot.ok()) << robot.error().message;
  auto profile = embody::LoadProfile(source / "profiles/tiago_dual.json", **robot);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  auto world = LoadWorld(source / "worlds/kitchen/kitchen.json", {}, d);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto s = Session::Create(*robot, *profile, *world);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ((*s)->sim_model().num_fingers(0), 5);
  EXPECT_EQ((*s)->sim_model().mjcf().find("hand_right_safety_box"), std::string::npos);
  EXPECT_NE((*s)->sim_model().mjcf().find("robot/hand_right_palm_link"), std::string::npos);

  const fs::path db = deimos::testing::TempDir("tiago_cup") / "demos.db";
  DemoOptions o;
  o.objects = {"cup"};
  o.per_object = 1;
  o.seed = 4;
  auto made = GenerateDemos(*robot, *profile, *world, db.string(), o);
  ASSERT_TRUE(made.ok()) << made.error().message;
  ASSERT_EQ(made->size(), 1u);
  EXPECT_EQ((*made)[0].hand, "right");
  EXPECT_TRUE((*made)[0].placed) << "the cup on the island";
}

// The lobby offers a generated kitchen: its world and its task card load into the catalog beside
// the project's kitchen, and a room made of it is a session in that kitchen.
TEST(CatalogTest, TheLobbyOffersAGeneratedKitchenWithItsCard) {
  const fs::path dir = deimos::testing::TempDir("catalog_generated");
  sim::KitchenOptions o;
  o.seed = 3;
  auto k = sim::GenerateKitchen(o);
  ASSERT_TRUE(k.ok()) << k.error().message;
  ASSERT_TRUE(sim::WriteKitchen(*k, dir / "kitchen_3", deimos::testing::SourceDir() / "worlds/kitchen").ok());
  const fs::path src = deimos::testing::SourceDir();
  Diagnostics d;
  auto catalog = Catalog::Load({{src / "robots/pr2/pr2.urdf", src / "profiles/pr2.json"}},
                               {src / "worlds/kitchen/kitchen.json", dir / "kitchen_3" / k->world_file}, {}, d);
  ASSERT_TRUE(catalog.ok()) << catalog.error().message;
  ASSERT_EQ((*catalog)->worlds().size(), 2u);
  const Catalog::World& w = (*catalog)->worlds()[1];
  EXPECT_EQ(w.model->name, "kitchen_3");
  ASSERT_FALSE(w.tasks.empty());
  EXPECT_EQ(w.tasks.back().name, "breakfast");
  auto made = (*catalog)->Create("", "kitchen_3", "breakfast");
  ASSERT_TRUE(made.ok()) << made.error().message;
  EXPECT_EQ(made->session->sim_model().world().name, "kitchen_3");
}

// In the generated kitchen of seed 1020 the source table stands between where the robot starts
// and the island it goes to, the island's side to work at facing away: the scripted person walks
// round the table to it and round both to the island, and puts every object on its place.
// Walking straight (the person before it walked round), the robot's body sweeps the objects
// off the table on the way in, and none is placed.
TEST(DemonstrationsTest, TheScriptedPersonWalksRoundWhatStandsInTheWay) {
  const fs::path dir = deimos::testing::TempDir("walk_round");
  auto world = GeneratedKitchen(1020, dir);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  DemoOptions o;
  o.per_object = 1;
  auto made = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "round.db").string(), o);
  ASSERT_TRUE(made.ok()) << made.error().message;
  ASSERT_EQ(made->size(), 3u);
  for (const DemoEpisode& e : *made) {
    EXPECT_TRUE(e.placed) << e.object;
    EXPECT_GE(e.walks_round, 1) << e.object;
  }
  o.person.walk_round = false;
  auto straight = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "straight.db").string(), o);
  ASSERT_TRUE(straight.ok()) << straight.error().message;
  for (const DemoEpisode& e : *straight) {
    EXPECT_FALSE(e.placed) << e.object << ": walking through the table";
    EXPECT_EQ(e.walks_round, 0);
  }
}

// In the generated kitchen of seed 5001 the target is a shelf at 0.95 m whose places are 0.23 m
// deep: a short person's robot (its torso follows their eyes) cannot reach them from where its
// base has room, and the gripper detaches. Still detached after their steps closer, the person
// rises on tiptoe and waits for the robot's torso: it goes 7 cm higher than on their heels
// (tiptoe = 0). (Whether that lets more of them put the bowl down attached is not shown: 2 of
// these 4 episodes let go detached either way.)
TEST(DemonstrationsTest, AShortPersonRisesOnTiptoeToAHighShelf) {
  const fs::path dir = deimos::testing::TempDir("tiptoe");
  auto world = GeneratedKitchen(5001, dir);
  ASSERT_TRUE(world.ok()) << world.error().message;
  ASSERT_NEAR(world->task->to.X_WF.translation().z(), 0.95, 0.01);
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  const int torso = base->mapping().profile().torso_dof;
  ASSERT_GE(torso, 0);
  // The highest the torso went in any episode of the store.
  auto highest = [&](const std::string& db) {
    auto store = record::OpenStore(db);
    EXPECT_TRUE(store.ok());
    auto episodes = (*store)->List();
    EXPECT_TRUE(episodes.ok());
    double top = -1;
    for (const record::EpisodeInfo& e : *episodes) {
      auto frames = (*store)->Frames(e.id);
      EXPECT_TRUE(frames.ok());
      for (const record::Frame& f : *frames) top = std::max(top, f.q[torso]);
    }
    return top;
  };
  DemoOptions o;
  o.per_object = 4;
  o.objects = {"bowl"};
  o.person.height_min = o.person.height_max = 1.58;
  auto up = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "tiptoe.db").string(), o);
  ASSERT_TRUE(up.ok()) << up.error().message;
  o.person.tiptoe = 0;
  auto flat = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "heels.db").string(), o);
  ASSERT_TRUE(flat.ok()) << flat.error().message;
  const double with = highest((dir / "tiptoe.db").string()), without = highest((dir / "heels.db").string());
  EXPECT_GT(with, without + 0.06) << "on tiptoe " << with << " m, on heels " << without << " m";
}

// The same shelf: out of the arm's reach even on tiptoe, a person inside the robot does not let go
// of the bowl where the robot's gripper is not (it would hang detached in the air, and the
// recording would hold a release the robot never made): they turn square to the shelf and come
// in, and still short, draw the hand back until the gripper is on it again and put the bowl
// down there, nearer the edge. Without those two the same people let go detached.
TEST(DemonstrationsTest, APersonWhoseRobotCannotReachThePlaceDrawsBackInsteadOfLettingGoDetached) {
  const fs::path dir = deimos::testing::TempDir("draw_back");
  auto world = GeneratedKitchen(5001, dir);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  DemoOptions o;
  o.per_object = 4;
  o.objects = {"bowl"};
  o.person.height_min = o.person.height_max = 1.58;
  auto drawn = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "drawn.db").string(), o);
  ASSERT_TRUE(drawn.ok()) << drawn.error().message;
  int short_of = 0;
  for (const DemoEpisode& e : *drawn) {
    EXPECT_FALSE(e.released_detached) << "episode " << e.id;
    EXPECT_TRUE(e.placed) << "episode " << e.id;
    EXPECT_LE(e.drawn_back, o.person.draw_back_max + 1e-9);
    short_of += e.drawn_back > 0;
  }
  EXPECT_GE(short_of, 1) << "the place is out of reach: some bowl goes down short of it";
  o.person.draw_back = 0;
  o.person.square_up = false;
  auto let_go = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "let_go.db").string(), o);
  ASSERT_TRUE(let_go.ok()) << let_go.error().message;
  int detached = 0;
  for (const DemoEpisode& e : *let_go) {
    detached += e.released_detached;
    EXPECT_EQ(e.drawn_back, 0.0);
  }
  EXPECT_GE(detached, 1) << "without drawing back, a person lets go detached";
}

// In kitchen 14009 the cup goes near the end of a counter, 0.3 m from the room's wall. A person
// with the cup in the left hand stands with the robot's base towards the wall. Carrying the cup,
// the robot's arms touch something at every spot along the edge, so the person steps along to
// the nearest spot where the robot's body has room; the arms do not count, because the person
// moves them. When only spots with room for the whole robot counted, none was found. The person
// then stood with the robot in the wall and let the cup go detached.
TEST(DemonstrationsTest, APersonPuttingSomethingDownNearAWallStandsWhereTheRobotsBodyHasRoom) {
  const fs::path dir = deimos::testing::TempDir("corner");
  auto world = GeneratedKitchen(14009, dir);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  DemoOptions o;
  o.per_object = 3;
  o.objects = {"cup"};
  o.person.right_handed = 0;
  o.person.height_min = o.person.height_max = 1.75;
  auto demos = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world, (dir / "corner.db").string(), o);
  ASSERT_TRUE(demos.ok()) << demos.error().message;
  for (const DemoEpisode& e : *demos) {
    EXPECT_EQ(e.hand, "left");
    EXPECT_FALSE(e.released_detached) << "episode " << e.id;
    EXPECT_TRUE(e.placed) << "episode " << e.id;
  }
}

// In kitchen 19002 the objects start on a shelf (0.48 m deep, 0.83 m high) with a stool beside
// it, and the bowl lies up to 0.3 m deep in it. Turned to the bowl, the robot's left shoulder
// touches the stool. A person who backed off at every such bump ended 0.37 m further from the
// shelf, out of reach, and gave up with nothing grasped (3 of these 10 episodes). Stepping along
// the edge away from the stool, every bowl is placed.
TEST(DemonstrationsTest, APersonWhoseShoulderTouchesAStoolBesideTheShelfStepsAwayFromIt) {
  const fs::path dir = deimos::testing::TempDir("stool");
  auto world = GeneratedKitchen(19002, dir);
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  DemoOptions o;
  o.per_object = 10;
  o.seed = 19001;
  o.objects = {"bowl"};
  int placed[2] = {0, 0};
  for (int away = 0; away < 2; ++away) {
    o.person.step_away_beside = away == 1;
    auto demos = GenerateDemos(base->shared_robot(), base->mapping().profile(), *world,
                               (dir / ("stool" + std::to_string(away) + ".db")).string(), o);
    ASSERT_TRUE(demos.ok()) << demos.error().message;
    for (const DemoEpisode& e : *demos) placed[away] += e.placed;
  }
  EXPECT_EQ(placed[1], 10);
  EXPECT_LE(placed[0], 8) << "backing off from the shelf at every bump";
}

// The IAI kitchen (../shared/worlds) has visuals only: its collision geometry is derived from
// its meshes. A cup dropped over the kitchen island lands on it, and the PR2 driven into the
// island collides with it.
TEST(IaiKitchenTest, CollisionGeometryFromItsMeshesHoldsACup) {
  Diagnostics d;
  const auto shared = deimos::testing::SharedDir();
  auto loaded = LoadWorld(shared / "worlds/iai_kitchen/urdf/IAI_kitchen.urdf", {shared / "worlds"}, d);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE(d.empty()) << d.Format();
  sim::WorldModel w = *loaded;
  EXPECT_TRUE(w.floor) << "a bare URDF world stands on a ground plane";
  int links_with = 0, links_showing = 0;
  for (const auto& l : w.furniture->links()) {
    links_showing += !l.visuals.empty();
    links_with += !l.visuals.empty() && !l.collisions.empty();
  }
  EXPECT_EQ(links_with, links_showing) << "every link that shows something can be touched";
  // The cup from the project's kitchen, 10 cm over the island (its top is at 0.85 m).
  Diagnostics od;
  auto kitchen = sim::LoadWorld(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.json", {}, od);
  ASSERT_TRUE(kitchen.ok());
  w.objects = {kitchen->objects[0]};
  w.objects[0].X_WO_spawn = MakeTransformRpy(Eigen::Vector3d(-1.05, 1.7, 0.95), Eigen::Vector3d::Zero());
  auto model = sim::SimModel::Create(w);
  ASSERT_TRUE(model.ok()) << model.error().message;
  sim::WorldState state(*model);
  std::vector<sim::Event> events;
  for (int i = 0; i < 180; ++i) {
    state.Step(1.0 / 90);
    events.insert(events.end(), state.events().begin(), state.events().end());
  }
  const RigidTransform X = state.ObjectPose(0);
  EXPECT_NEAR(X.translation().z(), 0.852, 0.004) << "on the island's top";
  EXPECT_GT((X.linear() * Eigen::Vector3d::UnitZ()).z(), std::cos(0.05));
  EXPECT_LT(state.ObjectSpeed(0), 1e-3);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0].type, sim::EventType::kSupportBegin);
  EXPECT_EQ(w.furniture->link(events[0].furniture_link).name, "kitchen_island");
}

// Furniture at rest stays at rest: the IAI kitchen's joints have no <dynamics>, and its dish
// washer and oven doors fell open under gravity within a second. With the simulation's holding
// friction (SimOptions::furniture_hold) every one of its 23 joints is where it started after 60 s,
// nothing touching it and nothing asleep; without it (furniture_hold 0, no floor) the doors fall.
TEST(IaiKitchenTest, ItsDoorsAndDrawersStayWhereTheyAreFor60Seconds) {
  Diagnostics d;
  const auto shared = deimos::testing::SharedDir();
  auto loaded = LoadWorld(shared / "worlds/iai_kitchen/urdf/IAI_kitchen.urdf", {shared / "worlds"}, d);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const sim::WorldModel& w = *loaded;
  ASSERT_EQ(w.furniture->num_dofs(), 23);
  auto run = [&](const sim::SimOptions& options, double seconds) {
    auto model = sim::SimModel::Create(w, nullptr, {}, options);
    EXPECT_TRUE(model.ok()) << model.error().message;
    sim::WorldState state(*model);
    std::vector<double> q0, q;
    state.FurnitureConfiguration(q0);
    for (int i = 0; i < static_cast<int>(seconds * 90); ++i) state.Step(1.0 / 90);
    state.FurnitureConfiguration(q);
    std::vector<double> moved(q.size());
    for (size_t k = 0; k < q.size(); ++k) moved[k] = std::abs(q[k] - q0[k]);
    return moved;
  };
  sim::SimOptions held;
  held.sleep = false;
  const std::vector<double> moved = run(held, 60);
  for (int k = 0; k < w.furniture->num_dofs(); ++k) {
    const model::Joint& j = w.furniture->joint(w.furniture->dofs()[k].joint);
    const double tolerance = j.type == model::JointType::kPrismatic ? 1e-3 : 0.01;
    EXPECT_LT(moved[k], tolerance) << j.name << " moved after 60 s";
  }
  sim::SimOptions loose = held;
  loose.furniture_hold = 0;
  loose.furniture_min_friction = 0;
  loose.furniture_damping = 0;
  const std::vector<double> fell = run(loose, 1);
  const int door = w.furniture->joint(*w.furniture->FindJoint("sink_area_dish_washer_door_joint")).q_start;
  EXPECT_GT(fell[door], 0.5) << "without the defaults the dish washer door falls open";
}

// The IAI kitchen as a world of the project's (worlds/iai_kitchen/iai_kitchen.json): its shared
// URDF found as package://iai_kitchen, a breakfast task from beside the sink to the island. The
// objects come to rest where they spawn on the sink area's counter, touching nothing but it, and
// the places are on the island's top; without the package path the error names the field.
TEST(IaiKitchenTest, ItsWorldFileLoadsTheSharedUrdfAndItsObjectsRestOnTheCounter) {
  Diagnostics d;
  const auto shared = deimos::testing::SharedDir();
  const auto file = deimos::testing::SourceDir() / "worlds/iai_kitchen/iai_kitchen.json";
  auto missing = LoadWorld(file, {}, d);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("iai_kitchen.json: furniture: "), std::string::npos) << missing.error().message;
  EXPECT_NE(missing.error().message.find("iai_kitchen"), std::string::npos);
  auto loaded = LoadWorld(file, {shared / "worlds"}, d);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const sim::WorldModel& w = *loaded;
  ASSERT_TRUE(w.task);
  EXPECT_EQ(w.name, "iai_kitchen");
  auto model = sim::SimModel::Create(w);
  ASSERT_TRUE(model.ok()) << model.error().message;
  sim::WorldState state(*model);
  for (int i = 0; i < 180; ++i) state.Step(1.0 / 90);
  for (int o = 0; o < model->get()->num_objects(); ++o) {
    const Eigen::Vector3d p = state.ObjectPose(o).translation(), spawn = w.objects[o].X_WO_spawn.translation();
    EXPECT_LT((p.head<2>() - spawn.head<2>()).norm(), 0.01) << w.objects[o].name;
    EXPECT_NEAR(p.z(), w.task->from.X_WF.translation().z(), 0.01) << w.objects[o].name << " on the counter's top";
    const auto [furniture, object] = state.support(o);
    ASSERT_GE(furniture, 0) << w.objects[o].name;
    EXPECT_EQ(w.furniture->link(furniture).name, "sink_area") << w.objects[o].name;
  }
  for (const sim::Placement& place : w.task->places) {
    const Eigen::Vector3d p_F = w.task->to.X_WF.inverse() * w.task->X_WO(place).translation();
    EXPECT_GT(p_F.x(), 0.1) << place.object;
    EXPECT_LT(p_F.x(), w.task->to.depth - 0.1) << place.object;
    EXPECT_LT(std::abs(p_F.y()), w.task->to.width / 2 - 0.1) << place.object;
  }
}

TEST(IaiKitchenTest, ThePr2CollidesWithTheIsland) {
  Diagnostics d;
  const auto shared = deimos::testing::SharedDir();
  auto loaded = LoadWorld(shared / "worlds/iai_kitchen/urdf/IAI_kitchen.urdf", {shared / "worlds"}, d);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  sim::WorldModel w = *loaded;
  w.X_WB_start = MakeTransformRpy(Eigen::Vector3d(0.3, 1.7, 0), Eigen::Vector3d(0, 0, M_PI));
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  auto robot = model::LoadUrdfFile(deimos::testing::SourceDir() / "robots/pr2/pr2.urdf", options, d);
  ASSERT_TRUE(robot.ok());
  auto model = sim::SimModel::Create(w, *robot);
  ASSERT_TRUE(model.ok()) << model.error().message;
  sim::WorldState state(*model);
  std::vector<double> q = (*robot)->ZeroConfiguration();
  std::vector<std::string> touched;
  for (double x = 0.3; x > -0.5; x -= 0.01) {  // forwards (facing -x) into the island at x = -0.67
    state.SetRobotTarget(MakeTransformRpy(Eigen::Vector3d(x, 1.7, 0), Eigen::Vector3d(0, 0, M_PI)), q);
    state.Step(1.0 / 90);
    for (const auto& e : state.events()) {
      if (e.type == sim::EventType::kCollisionBegin) touched.push_back((*robot)->link(e.robot_link).name + "/" + w.furniture->link(e.furniture_link).name);
    }
  }
  ASSERT_FALSE(touched.empty());
  EXPECT_NE(std::find(touched.begin(), touched.end(), "base_link/kitchen_island"), touched.end()) << ::testing::PrintToString(touched);
}

}  // namespace
}  // namespace deimos::session

namespace deimos::session {
namespace {

TEST(SessionTest, AProfileCanAskForLocomotion) {
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto robot = model::LoadUrdfFile(deimos::testing::SourceDir() / "robots/pr2/pr2.urdf", options, d);
  std::ifstream in(deimos::testing::SourceDir() / "profiles/pr2.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("\"base\": {"), 9, "\"base\": {\"mode\": \"locomotion\", ");
  auto profile = embody::ParseProfile(text, "pr2_locomotion.json", **robot);
  ASSERT_TRUE(profile.ok()) << profile.error().message;
  EXPECT_TRUE(profile->locomotion);
  auto world = sim::LoadWorld(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.json", {}, d);
  auto session = Session::Create(*robot, *profile, *world);
  ASSERT_TRUE(session.ok());
  EXPECT_EQ((*session)->mapping().options().base, embody::BaseMode::kLocomotion);
  // The person stands still and pushes the left stick forward for a second: the robot walks.
  embody::OperatorInput input;
  input.X_SH = MakeTransformRpy(Eigen::Vector3d(0, 0, 1.64), Eigen::Vector3d::Zero());
  input.hands[0].connected = true;
  input.hands[0].thumbstick = Eigen::Vector2d(0, 1);
  input.hands[0].X_SG = MakeTransformRpy(Eigen::Vector3d(0.6, 0.25, 1.0), Eigen::Vector3d::Zero());
  const double x0 = (*session)->world().X_WB().translation().x();
  for (int i = 1; i <= 90; ++i) {
    input.time = i / 90.0;
    (*session)->Tick(input);
  }
  EXPECT_GT((*session)->world().X_WB().translation().x() - x0, 0.3);
}

}  // namespace
}  // namespace deimos::session

// The per-tick path allocates nothing: a whole scripted episode (walking, grasping, carrying,
// placing), counted tick by tick after a warm-up second, through the one tick every program uses.
namespace deimos::session {
namespace {

TEST(AllocationTest, SessionTickAndWorldStepDoNotAllocate) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  auto script = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_to_island.json",
                                   session->sim_model().world().X_WB_start);
  ASSERT_TRUE(script.ok()) << script.error().message;
  ScriptCommander commander(*script->op);
  Command command;
  int ticks = 0, allocating = 0, with_events = 0;
  std::size_t worst = 0;
  while (!commander.done()) {
    commander.Next(*session, command);  // the script's own queue is not the tick's
    const std::size_t before = deimos::testing::AllocationCount();
    RunTick(*session, command);
    const std::size_t n = deimos::testing::AllocationCount() - before;
    if (++ticks <= 90) continue;  // the first second sizes every buffer
    const bool events = !session->body_events().empty() || !session->world().events().empty();
    with_events += events;
    if (n > 0 && !events) {
      ++allocating;
      worst = std::max(worst, n);
    }
  }
  std::printf("%d ticks, %d with events; ticks without events that allocated: %d (worst %zu allocations)\n", ticks,
              with_events, allocating, worst);
  EXPECT_GT(ticks, 900);
  EXPECT_GT(with_events, 0) << "the episode grasps and places: it has events";
  EXPECT_EQ(allocating, 0) << "a tick without events allocated (worst " << worst << ")";

  // The world alone, held: the robot still, the objects resting (the first Hold() sizes its
  // copy of the configuration).
  session->Hold();
  const std::size_t before = deimos::testing::AllocationCount();
  for (int i = 0; i < 200; ++i) session->Hold();
  EXPECT_EQ(deimos::testing::AllocationCount() - before, 0u) << "WorldState::Step allocated";
}

}  // namespace
}  // namespace deimos::session

// The seam for the robot commanding itself (issue 14's executor): a robot-commanded tick moves
// the robot where it was told, within its limits, and records what it really did.
namespace deimos::session {
namespace {

TEST(CommandTest, TheRobotCommandsItselfAndTheFrameSaysWhatItDid) {
  auto session = KitchenSession();
  ASSERT_TRUE(session);
  const model::RobotModel& robot = session->mapping().robot();
  const auto store_file = deimos::testing::TempDir("drive") / "episodes.db";
  auto store = record::OpenSqliteStore(store_file);
  ASSERT_TRUE(store.ok());
  auto recorder = record::Recorder::Start(std::move(store).value(), EpisodeInfoOf(*session, "drive", "test"));
  ASSERT_TRUE(recorder.ok());
  Command command;
  command.source = Command::Source::kRobot;
  command.X_WB = session->sim_model().world().X_WB_start;
  command.X_WB.translation().x() -= 0.2;  // a step back
  command.q = robot.ZeroConfiguration();
  const std::optional<int> found = robot.FindDof("torso_lift_joint");
  ASSERT_TRUE(found);
  const int torso = *found;
  command.q[torso] = 5.0;  // beyond its upper limit
  for (int i = 0; i < 30; ++i) RunTick(*session, command, recorder->get());
  EXPECT_TRUE(session->commanded());
  EXPECT_TRUE(session->body_events().empty()) << "no person, no mapping events";
  const model::Dof& d = robot.dofs()[torso];
  EXPECT_LE(session->world().robot_q()[torso], d.upper + 1e-9) << "the world keeps the robot within its limits";
  EXPECT_NEAR(session->world().X_WB().translation().x(), command.X_WB.translation().x(), 1e-6);
  // The recorded frame is what the robot did: each arm attached, its tool target where the
  // joints put it.
  kinematics::KinematicsData fk(robot);
  kinematics::ForwardKinematics(robot, fk, session->world().robot_q(), session->world().X_WB());
  const embody::ArmProfile& right = session->mapping().profile().arms[0];
  const RigidTransform X_WC = fk.X_WL(session->mapping().chain(0).tip_link()) * right.X_TC;
  EXPECT_TRUE(session->body().arms[0].attached);
  EXPECT_LT((session->body().arms[0].X_WC_target.translation() - X_WC.translation()).norm(), 1e-9);
  ASSERT_TRUE((*recorder)->Finish(1).ok());
  auto reopened = record::OpenSqliteStore(store_file);
  ASSERT_TRUE(reopened.ok());
  auto frames = (*reopened)->Frames(1);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  ASSERT_EQ(frames->size(), 30u);
  EXPECT_EQ(frames->back().q[torso], session->world().robot_q()[torso]);
  EXPECT_TRUE(frames->back().arms[0].attached);
  // A configuration of the wrong size is the caller's mistake, said so.
  command.q.pop_back();
  EXPECT_THROW(RunTick(*session, command), std::invalid_argument);
}

}  // namespace
}  // namespace deimos::session
