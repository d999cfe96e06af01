// The robot alone: learning gives the candidates a recorded episode implies, one seeded cup run
// succeeds within every joint and velocity limit and replays identically, a blocked island
// gives "no base pose found", a base in a table's leg steps clear of it, the torso rises.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "deimos/act/evaluation.h"
#include "deimos/act/test/worlds.h"
#include "deimos/common/testing.h"
#include "deimos/learn/learner.h"
#include "deimos/session/demonstrations.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::act {
namespace {

namespace fs = std::filesystem;
using session::testing::KitchenSession;
using testing::HighShelfLowTableTwoCups;
using testing::LowShelfHighCounter;
using testing::LowTableHighIsland;

learn::LearnOptions OptionsFor(const session::Session& s) {
  learn::LearnOptions o;
  o.task = *s.sim_model().world().task;
  o.X_WS = s.sim_model().world().X_WB_start;
  o.kinematics.robot = s.shared_robot();
  o.kinematics.torso_dof = s.mapping().profile().torso_dof;
  for (const embody::ArmProfile& a : s.mapping().profile().arms) {
    o.kinematics.arms.push_back({a.name, s.shared_robot()->FindLink(a.tip).value_or(-1), a.X_TC, a.hand});
  }
  return o;
}

// Records the person of `script` (a JSON script, docs/cli.md) in the project's kitchen into the
// store `db` as one episode and learns from it.
Result<learn::SkillModel> LearnFromScript(const std::string& db, const std::string& script, const std::string& name) {
  auto s = KitchenSession();
  if (!s) return InvalidInput("no kitchen session");
  auto store = record::OpenStore(db);
  if (!store.ok()) return store.error();
  auto recorder = record::Recorder::Start(std::move(store).value(), session::EpisodeInfoOf(*s, "breakfast", "test"));
  if (!recorder.ok()) return recorder.error();
  auto op = embody::ParseScript(script, name + ".json", s->sim_model().world().X_WB_start);
  if (!op.ok()) return op.error();
  session::ScriptCommander commander(*op->op);
  session::Run(*s, commander, recorder->get());
  if (Status f = (*recorder)->Finish(s->world().time()); !f.ok()) return f.error();
  auto reopened = record::OpenStore(db);
  if (!reopened.ok()) return reopened.error();
  return learn::Learn(**reopened, {}, OptionsFor(*s));
}

// The IAI kitchen's world file of the project's, its URDF from ../shared.
Result<sim::WorldModel> IaiKitchen() {
  Diagnostics d;
  return session::LoadWorld(deimos::testing::SourceDir() / "worlds/iai_kitchen/iai_kitchen.json",
                            {deimos::testing::SharedDir() / "worlds"}, d);
}

// `per_object` episodes of the scripted person with each of `objects` in `world` (demonstration
// seed `seed`) recorded into `db`, and the skills learned from them there.
Result<learn::SkillModel> LearnInWorld(const session::Session& base, const sim::WorldModel& world, const std::string& db,
                                       const std::vector<std::string>& objects, int per_object, std::uint64_t seed) {
  session::DemoOptions demos;
  demos.objects = objects;
  demos.per_object = per_object;
  demos.seed = seed;
  auto made = session::GenerateDemos(base.shared_robot(), base.mapping().profile(), world, db, demos);
  if (!made.ok()) return made.error();
  auto store = record::OpenStore(db);
  if (!store.ok()) return store.error();
  learn::LearnOptions lo = OptionsFor(base);
  lo.task = *world.task;
  lo.X_WS = world.X_WB_start;
  lo.world_name = world.name;
  lo.world_hash = world.content_hash;
  return learn::Learn(**store, {}, lo);
}

// The cup episode of worlds/kitchen/scripts/cup_to_island.json, recorded once for the suite.
class ActTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(deimos::testing::TempDir("act_test"));
    db_ = new std::string((*dir_ / "cup.db").string());
    auto s = KitchenSession();
    ASSERT_TRUE(s);
    auto store = record::OpenStore(*db_);
    ASSERT_TRUE(store.ok()) << store.error().message;
    auto recorder = record::Recorder::Start(std::move(store).value(), session::EpisodeInfoOf(*s, "breakfast", "test"));
    ASSERT_TRUE(recorder.ok());
    session::testing::RecordScript(*s, "cup_to_island", **recorder);
    ASSERT_TRUE((*recorder)->Finish(s->world().time()).ok());
    auto reopened = record::OpenStore(*db_);
    ASSERT_TRUE(reopened.ok());
    auto skills = learn::Learn(**reopened, {}, OptionsFor(*s));
    ASSERT_TRUE(skills.ok()) << skills.error().message;
    skills_ = new learn::SkillModel(*skills);
  }
  static fs::path* dir_;
  static std::string* db_;
  static learn::SkillModel* skills_;
};
fs::path* ActTest::dir_ = nullptr;
std::string* ActTest::db_ = nullptr;
learn::SkillModel* ActTest::skills_ = nullptr;

// The script walks the feet to (0.70, -0.45) facing +x and takes the cup at (1.40, -0.45, 0.90)
// by its rim at (1.358, -0.45, 0.985) from 11.5 cm above, then lifts the hand to 1.15 m.
TEST_F(ActTest, LearnsTheCandidatesTheEpisodeImplies) {
  ASSERT_TRUE(skills_);
  EXPECT_EQ(skills_->report.episodes, 1);
  EXPECT_EQ(skills_->report.accepted, 1);
  const learn::ObjectSkill* cup = skills_->Find("cup");
  ASSERT_TRUE(cup);
  ASSERT_EQ(cup->grasps.size(), 1u);
  ASSERT_EQ(cup->places.size(), 1u);
  const learn::GraspCandidate& g = cup->grasps[0];
  EXPECT_EQ(g.arm, "right");
  // The base in the sink counter's edge frame (edge at x = 1.18, abreast of the cup): about
  // half a metre out, straight in front, facing the counter. The base follows the head, which
  // is a few centimetres behind the feet's point (the head pan axis).
  EXPECT_NEAR(g.base[0], 0.70 - 1.18, 0.08);
  EXPECT_NEAR(g.base[1], 0.0, 0.03);
  EXPECT_NEAR(g.base[2], 0.0, 0.05);
  // The tool in the cup's frame: on the near rim, 8.5 cm up, pointing down.
  EXPECT_NEAR(g.X_OC.translation().x(), 1.358 - 1.40, 0.01);
  EXPECT_NEAR(g.X_OC.translation().y(), 0.0, 0.01);
  EXPECT_NEAR(g.X_OC.translation().z(), 0.985 - 0.90, 0.01);
  EXPECT_NEAR((g.X_OC.linear() * Eigen::Vector3d::UnitX()).z(), -1.0, 0.02) << "the tool points down";
  EXPECT_LT(g.approach.z(), -0.9) << "it came in from above";
  EXPECT_NEAR(g.lift, 1.15 - 0.985, 0.03);
  EXPECT_GT(g.torso, 0.0);
  // The place: the base beside the island's edge, facing it (the edge frame's x points into it).
  EXPECT_NEAR(cup->places[0].base[2], 0.0, 0.1);
  EXPECT_LT(cup->places[0].base[0], -0.3);
  EXPECT_LT(cup->places[0].error, 0.05);
  // The JSON form reads back the same.
  auto again = learn::ParseSkills(learn::ToJson(*skills_), "skills.json");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_NEAR(again->Find("cup")->grasps[0].X_OC.translation().z(), g.X_OC.translation().z(), 1e-12);
  EXPECT_EQ(again->Find("cup")->grasps[0].arm, "right");
}

TEST_F(ActTest, BadSkillFilesAreNamedErrors) {
  auto e = learn::ParseSkills("{\"format\": \"deimos-skills/1\", \"objects\": [{\"object\": \"cup\", \"grasps\": [{\"base\": [1, 2]}], \"places\": []}]}",
                              "s.json");
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("s.json: objects[0].grasps[0].base"), std::string::npos) << e.error().message;
  EXPECT_FALSE(learn::ParseSkills("[]", "s.json").ok());
  EXPECT_FALSE(learn::LoadSkills("/nonexistent/skills.json").ok());
}

// A dropped object is told apart and left out, with its reason counted.
TEST_F(ActTest, LeavesOutADroppedPickAndPlace) {
  const std::string script = R"({"name": "drop", "person": {"height": 1.75, "seed": 1}, "steps": [
    {"do": "walk_to", "xy": [0.70, -0.45], "yaw": 0},
    {"do": "reach", "hand": "right", "xyz": [1.358, -0.45, 1.10], "rpy": [1.5708, 1.5708, 0], "duration": 1.5},
    {"do": "reach", "hand": "right", "xyz": [1.358, -0.45, 0.985], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
    {"do": "squeeze", "hand": "right", "trigger": 1.0, "duration": 0.5},
    {"do": "reach", "hand": "right", "xyz": [1.30, -0.45, 1.15], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
    {"do": "walk_to", "xy": [0.0, -0.45], "yaw": 3.14159},
    {"do": "squeeze", "hand": "right", "trigger": 0.0, "duration": 0.4},
    {"do": "wait", "duration": 1.5}]})";
  auto skills = LearnFromScript((*dir_ / "dropped.db").string(), script, "drop");
  ASSERT_TRUE(skills.ok()) << skills.error().message;
  EXPECT_EQ(skills->report.accepted, 0);
  int left_out = 0;
  for (const auto& [why, n] : skills->report.rejected) left_out += n;
  EXPECT_EQ(left_out, skills->report.pick_and_places);
  EXPECT_GE(left_out, 1);
}

// A gripper that detached on the way (the hand raised out of the arm's reach with the cup, then
// lowered again) and was attached again before the release leaves a demonstration; one that
// is still detached when the hand lets go (pushed on along the island, past the arm's reach) is left out as
// "released detached".
TEST_F(ActTest, ADetachOnTheWayIsKeptAReleaseDetachedIsLeftOut) {
  auto record = [&](const std::string& name, const std::string& carry, const std::string& release) {
    auto s = KitchenSession();
    EXPECT_TRUE(s);
    const std::string db = (*dir_ / (name + ".db")).string();
    auto store = record::OpenStore(db);
    EXPECT_TRUE(store.ok());
    auto recorder = record::Recorder::Start(std::move(store).value(), session::EpisodeInfoOf(*s, "breakfast", "test"));
    EXPECT_TRUE(recorder.ok());
    const std::string script = R"({"name": ")" + name + R"(", "person": {"height": 1.75, "seed": 1}, "steps": [
      {"do": "walk_to", "xy": [0.70, -0.45], "yaw": 0},
      {"do": "look_at", "xyz": [1.40, -0.45, 0.90]},
      {"do": "reach", "hand": "right", "xyz": [1.358, -0.45, 1.10], "rpy": [1.5708, 1.5708, 0], "duration": 1.5},
      {"do": "reach", "hand": "right", "xyz": [1.358, -0.45, 0.985], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
      {"do": "squeeze", "hand": "right", "trigger": 1.0, "duration": 1.2},
      {"do": "reach", "hand": "right", "xyz": [1.30, -0.45, 1.15], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},)" +
                               carry + R"(
      {"do": "walk_to", "xy": [-0.55, 0.0], "yaw": 3.14159},
      {"do": "look_at", "xyz": [-1.30, 0.0, 0.92]},
      {"do": "reach", "hand": "right", "xyz": [-1.26, 0.0, 1.10], "rpy": [1.5708, 1.5708, 3.14159], "duration": 1.5},
      {"do": "reach", "hand": "right", "xyz": [-1.26, 0.0, 1.01], "rpy": [1.5708, 1.5708, 3.14159], "duration": 1.0},)" +
                               release + R"(
      {"do": "squeeze", "hand": "right", "trigger": 0.0, "duration": 1.2},
      {"do": "rest", "hand": "right"},
      {"do": "wait", "duration": 1.0}]})";
    auto op = embody::ParseScript(script, name + ".json", s->sim_model().world().X_WB_start);
    EXPECT_TRUE(op.ok()) << op.error().message;
    session::ScriptCommander commander(*op->op);
    session::Run(*s, commander, recorder->get());
    EXPECT_TRUE((*recorder)->Finish(s->world().time()).ok());
    auto reopened = record::OpenStore(db);
    EXPECT_TRUE(reopened.ok());
    auto events = (*reopened)->Events(1);
    int detached = 0;
    for (const record::EventRecord& e : *events) detached += e.kind == "detached";
    EXPECT_GE(detached, 1) << name << ": the hand never left the arm's reach";
    auto skills = learn::Learn(**reopened, {}, OptionsFor(*s));
    EXPECT_TRUE(skills.ok()) << skills.error().message;
    return skills->report;
  };
  const std::string out_of_reach = R"(
      {"do": "reach", "hand": "right", "xyz": [1.30, -0.45, 2.30], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
      {"do": "wait", "duration": 0.5},
      {"do": "reach", "hand": "right", "xyz": [1.30, -0.45, 1.15], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
      {"do": "wait", "duration": 0.5},)";
  const learn::LearnReport kept = record("detached_on_the_way", out_of_reach, "");
  EXPECT_EQ(kept.pick_and_places, 1);
  EXPECT_EQ(kept.accepted, 1);
  const std::string up = R"(
      {"do": "reach", "hand": "right", "xyz": [-2.2, 0.0, 1.02], "rpy": [1.5708, 1.5708, 3.14159], "duration": 1.0},)";
  const learn::LearnReport left = record("released_detached", "", up);
  EXPECT_EQ(left.accepted, 0);
  EXPECT_EQ(left.rejected.count("released detached"), 1u) << [&] { std::string w; for (const auto& [k, n] : left.rejected) w += k + " "; return w; }();
}

// An episode in which nothing was grasped (the person walked up to the island and reached, and
// the hand closed on air) is no pick-and-place, and the report says so: it is left out whole as
// "nothing grasped", so that a world's count of the scripted person's pick-and-places includes it.
TEST_F(ActTest, AnEpisodeInWhichNothingWasGraspedIsCountedAsLeftOut) {
  const std::string script = R"({"name": "air", "person": {"height": 1.75, "seed": 1}, "steps": [
      {"do": "walk_to", "xy": [0.70, -0.45], "yaw": 0},
      {"do": "reach", "hand": "right", "xyz": [1.10, -0.10, 1.20], "rpy": [1.5708, 1.5708, 0], "duration": 1.0},
      {"do": "squeeze", "hand": "right", "trigger": 1.0, "duration": 1.2},
      {"do": "wait", "duration": 1.0}]})";
  auto skills = LearnFromScript((*dir_ / "nothing.db").string(), script, "air");
  ASSERT_TRUE(skills.ok()) << skills.error().message;
  EXPECT_EQ(skills->report.episodes, 1);
  EXPECT_EQ(skills->report.pick_and_places, 0);
  EXPECT_EQ(skills->report.episodes_left_out, (std::map<std::string, int>{{learn::kNothingGrasped, 1}}));
}

// Episodes know their world. A cup episode recorded in a copy of the rearranged kitchen, learned
// with the project's kitchen as the given world: judged in the world it was recorded in (its
// world file, its island turned 90 degrees), not rejected as placed elsewhere; left out or judged
// in the given world when asked; left out, saying so, once its world file has changed.
TEST(LearnWorldsTest, AnEpisodeIsJudgedInTheWorldItWasRecordedIn) {
  const fs::path dir = deimos::testing::TempDir("learn_worlds");
  fs::copy(deimos::testing::SourceDir() / "worlds/kitchen", dir / "kitchen", fs::copy_options::recursive);
  const fs::path rearranged = dir / "kitchen/kitchen_rearranged.json";
  auto s = KitchenSession();
  ASSERT_TRUE(s);
  Diagnostics d;
  auto world = session::LoadWorld(rearranged, {}, d);
  ASSERT_TRUE(world.ok()) << world.error().message;
  EXPECT_EQ(world->content_hash.size(), 16u);
  EXPECT_NE(world->content_hash, s->sim_model().world().content_hash);
  const std::string db = (dir / "demos.db").string();
  session::DemoOptions demos;
  demos.objects = {"cup"};
  demos.per_object = 1;
  auto made = session::GenerateDemos(s->shared_robot(), s->mapping().profile(), *world, db, demos);
  ASSERT_TRUE(made.ok()) << made.error().message;
  ASSERT_TRUE((*made)[0].placed);
  auto store = record::OpenStore(db);
  ASSERT_TRUE(store.ok());
  auto info = (*store)->Get((*made)[0].id);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->world, "deimos_kitchen_rearranged");
  EXPECT_EQ(fs::path(info->world_file), fs::absolute(rearranged).lexically_normal());
  EXPECT_EQ(info->world_hash, world->content_hash);

  learn::LearnOptions o = OptionsFor(*s);  // the project's kitchen is the given world
  o.world_name = s->sim_model().world().name;
  o.world_hash = s->sim_model().world().content_hash;
  auto own = learn::Learn(**store, {}, o);
  ASSERT_TRUE(own.ok()) << own.error().message;
  EXPECT_EQ(own->report.accepted, 1) << learn::ToJson(*own);
  EXPECT_EQ(own->report.worlds, (std::map<std::string, int>{{"deimos_kitchen_rearranged", 1}}));
  EXPECT_TRUE(own->report.episodes_left_out.empty());

  o.other_worlds = learn::OtherWorlds::kLeaveOut;
  auto left = learn::Learn(**store, {}, o);
  ASSERT_TRUE(left.ok());
  EXPECT_EQ(left->report.accepted, 0);
  EXPECT_EQ(left->report.episodes_left_out,
            (std::map<std::string, int>{{"recorded in deimos_kitchen_rearranged (not the given world)", 1}}));

  o.other_worlds = learn::OtherWorlds::kGiven;  // the rearranged island is not where the kitchen's is
  auto given = learn::Learn(**store, {}, o);
  ASSERT_TRUE(given.ok());
  EXPECT_EQ(given->report.accepted, 0);
  EXPECT_EQ(given->report.worlds, (std::map<std::string, int>{{"deimos_kitchen", 1}}));

  std::ofstream(rearranged, std::ios::app) << "\n";  // the world file changes after the recording
  o.other_worlds = learn::OtherWorlds::kOwn;
  auto changed = learn::Learn(**store, {}, o);
  ASSERT_TRUE(changed.ok());
  EXPECT_EQ(changed->report.accepted, 0);
  ASSERT_EQ(changed->report.episodes_left_out.size(), 1u);
  EXPECT_NE(changed->report.episodes_left_out.begin()->first.find("kitchen_rearranged.json has changed since"), std::string::npos)
      << changed->report.episodes_left_out.begin()->first;
}

// The limits and identity of one seeded cup run, ticked here to see every tick.
struct CupRun {
  std::vector<ActEvent> events;
  std::vector<ObjectRun> runs;
  RigidTransform X_WO = RigidTransform::Identity();
  int ticks = 0;
  double worst_position = 0, worst_velocity = 0;  // beyond the limits (rad or m, ratio - 1)
  std::string worst_dof;
};

CupRun RunCup(const learn::SkillModel& skills, const sim::WorldModel* world = nullptr, BasePoses poses = BasePoses::kSkills) {
  CupRun r;
  auto base = KitchenSession();
  if (!base) return r;
  const sim::WorldModel w = session::Scatter(world ? *world : base->sim_model().world(), 11, 0.05, {"cup"});
  auto created = session::Session::Create(base->shared_robot(), base->mapping().profile(), w);
  EXPECT_TRUE(created.ok()) << created.error().message;
  if (!created.ok()) return r;
  session::Session& s = **created;
  ExecutorOptions eo;
  eo.seed = 5;
  eo.objects = {"cup"};
  eo.base_poses = poses;
  eo.arm_plan.time_budget = 1e9;
  auto ex = Executor::Create(s, skills, eo);
  EXPECT_TRUE(ex.ok()) << ex.error().message;
  if (!ex.ok()) return r;
  const model::RobotModel& robot = *s.shared_robot();
  std::vector<double> last(s.world().robot_q().begin(), s.world().robot_q().end());
  RigidTransform last_base = s.world().X_WB();
  session::Command c;
  const double dt = 1.0 / s.rate();
  while (!(*ex)->done() && r.ticks < 60 * 90) {
    (*ex)->Next(s, c);
    session::RunTick(s, c);
    ++r.ticks;
    // Position limits: what the robot did; velocity limits: what it was commanded (the
    // simulation's grasp lets the fingers snap by its release margin when it lets go).
    for (int k = 0; k < robot.num_dofs(); ++k) {
      const model::Dof& d = robot.dofs()[k];
      if (d.bounded) r.worst_position = std::max({r.worst_position, d.lower - s.world().robot_q()[k], s.world().robot_q()[k] - d.upper});
    }
    const std::vector<double>& q = c.q;
    for (int k = 0; k < robot.num_dofs(); ++k) {
      const model::Dof& d = robot.dofs()[k];
      if (d.bounded) r.worst_position = std::max({r.worst_position, d.lower - q[k], q[k] - d.upper});
      const double v = robot.joint(d.joint).limits.velocity;
      if (v > 0 && std::abs(q[k] - last[k]) / (v * dt) - 1 > r.worst_velocity) {
        r.worst_velocity = std::abs(q[k] - last[k]) / (v * dt) - 1;
        r.worst_dof = d.name + " at tick " + std::to_string(r.ticks);
      }
    }
    last.assign(q.begin(), q.end());
    const BaseLimits limits;
    const double moved = (c.X_WB.translation() - last_base.translation()).head<2>().norm();
    r.worst_velocity = std::max(r.worst_velocity, moved / (limits.speed * dt) - 1);
    last_base = c.X_WB;
  }
  r.events = (*ex)->events();
  r.runs = (*ex)->runs();
  r.X_WO = s.world().ObjectPose(w.FindObject("cup"));
  return r;
}

TEST_F(ActTest, OneSeededCupRunSucceedsWithinTheLimitsAndRepeats) {
  ASSERT_TRUE(skills_);
  const CupRun a = RunCup(*skills_);
  ASSERT_EQ(a.runs.size(), 1u);
  EXPECT_TRUE(a.runs[0].fetched);
  EXPECT_TRUE(a.runs[0].released);
  EXPECT_EQ(a.runs[0].failure, "") << a.runs[0].failure_stage;
  bool placed = false;
  for (const ActEvent& e : a.events) placed = placed || e.what == "placed";
  EXPECT_TRUE(placed);
  EXPECT_LE(a.worst_position, 1e-9) << "a joint beyond its limits";
  EXPECT_LE(a.worst_velocity, 1e-6) << "a joint faster than its velocity limit: " << a.worst_dof;
  EXPECT_LT(a.ticks, 60 * 90);
  // The same seed: the same decisions, tick for tick, and the cup exactly where it was.
  const CupRun b = RunCup(*skills_);
  EXPECT_EQ(a.ticks, b.ticks);
  ASSERT_EQ(a.events.size(), b.events.size());
  for (size_t i = 0; i < a.events.size(); ++i) EXPECT_EQ(a.events[i].ToJson(), b.events[i].ToJson());
  EXPECT_TRUE(a.X_WO.isApprox(b.X_WO, 0)) << "the cup ended elsewhere";
}

// The hand-written baseline: base poses facing the counter's edge, clear of it, the nearest to
// that first; the grasps still the skill's. It finds one within a few candidates.
TEST_F(ActTest, TheHeuristicBaselineStandsFacingTheEdge) {
  ASSERT_TRUE(skills_);
  const CupRun r = RunCup(*skills_, nullptr, BasePoses::kHeuristic);
  ASSERT_EQ(r.runs.size(), 1u);
  EXPECT_EQ(r.runs[0].failure, "") << r.runs[0].failure_stage;
  EXPECT_TRUE(r.runs[0].released);
  EXPECT_LE(r.runs[0].fetch_candidates, 10);
  EXPECT_LE(r.runs[0].deliver_candidates, 10);
  EXPECT_LE(r.worst_position, 1e-9);
  EXPECT_LE(r.worst_velocity, 1e-6) << r.worst_dof;
}

// The project's kitchen with `links` (URDF links and their joints to "room") added, written under `dir`.
Result<sim::WorldModel> KitchenWith(const std::string& links, const fs::path& dir) {
  const fs::path src = deimos::testing::SourceDir() / "worlds/kitchen";
  std::ifstream in(src / "kitchen.urdf");
  std::stringstream urdf;
  urdf << in.rdbuf();
  std::string text = urdf.str();
  text.replace(text.rfind("</robot>"), 8, links + "\n</robot>");
  fs::create_directories(dir);
  std::ofstream(dir / "kitchen.urdf") << text;
  std::ifstream wj(src / "kitchen.json");
  std::stringstream world_text;
  world_text << wj.rdbuf();
  const std::string objects = std::regex_replace(world_text.str(), std::regex("\"objects/"), "\"" + (src / "objects").string() + "/");
  std::ofstream(dir / "kitchen.json") << objects;
  Diagnostics d;
  return session::LoadWorld(dir / "kitchen.json", {}, d);
}

// The island walled in: the robot fetches the cup, then says it found no base pose to deliver
// it from (after a bounded number of tries), instead of searching forever.
TEST_F(ActTest, ABlockedIslandGivesNoBasePoseFound) {
  ASSERT_TRUE(skills_);
  // A wall 1.2 m high all round the island, 0.1 m out from it.
  auto world = KitchenWith(R"(<link name="barrier">
    <collision><origin xyz="-0.92 0 0.6"/><geometry><box size="0.05 2.0 1.2"/></geometry></collision>
    <collision><origin xyz="-2.08 0 0.6"/><geometry><box size="0.05 2.0 1.2"/></geometry></collision>
    <collision><origin xyz="-1.5 0.93 0.6"/><geometry><box size="1.2 0.05 1.2"/></geometry></collision>
    <collision><origin xyz="-1.5 -0.93 0.6"/><geometry><box size="1.2 0.05 1.2"/></geometry></collision>
  </link>
  <joint name="barrier_joint" type="fixed"><parent link="room"/><child link="barrier"/></joint>)",
                           *dir_ / "blocked");
  ASSERT_TRUE(world.ok()) << world.error().message;
  const CupRun r = RunCup(*skills_, &*world);
  ASSERT_EQ(r.runs.size(), 1u);
  EXPECT_TRUE(r.runs[0].fetched);
  EXPECT_EQ(r.runs[0].failure_stage, "deliver");
  EXPECT_EQ(r.runs[0].failure, "no_base_pose");
  EXPECT_EQ(r.runs[0].deliver_candidates, ExecutorOptions{}.max_base_candidates);
}

// Where the skill's base pose for the cup puts the base into a table's leg (a post 6 cm square
// set into the base's right side there, the side of the arm that takes the cup), the robot
// stands the nearest pose clear of it, along the counter, and still takes the cup at its first
// candidate; not allowed to move (clear_max 0), that candidate is turned away for the post.
TEST_F(ActTest, ABaseInATableLegStepsClearOfIt) {
  ASSERT_TRUE(skills_);
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  TrialSpec spec;
  spec.seed = 3;
  spec.options.objects = {"cup"};
  auto free = RunTrial(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), *skills_, spec);
  ASSERT_TRUE(free.ok()) << free.error().message;
  const ActEvent* first = nullptr;
  for (const ActEvent& e : free->events) {
    if (!first && e.stage == "fetch" && e.what == "base_pose") first = &e;
  }
  ASSERT_TRUE(first);
  ASSERT_EQ(first->tried, 1) << "the skill's first candidate is not free in the kitchen as it is";
  // The post's centre 0.10 m behind the base's centre and 0.31 m to its right: inside its
  // footprint (0.67 m square) by 5 cm, 0.70 m high.
  const RigidTransform X_WB = YawFrame(Eigen::Vector3d(first->x, first->y, 0), first->yaw);
  const Eigen::Vector3d p = X_WB * Eigen::Vector3d(-0.10, -0.31, 0.35);
  char post[512];
  std::snprintf(post, sizeof post, R"(<link name="leg"><collision><origin xyz="%.4f %.4f %.4f" rpy="0 0 %.4f"/>
    <geometry><box size="0.06 0.06 0.70"/></geometry></collision></link>
  <joint name="leg_joint" type="fixed"><parent link="room"/><child link="leg"/></joint>)",
                p.x(), p.y(), p.z(), first->yaw);
  auto world = KitchenWith(post, *dir_ / "leg");
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto moved = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills_, spec);
  ASSERT_TRUE(moved.ok()) << moved.error().message;
  ASSERT_EQ(moved->objects.size(), 1u);
  EXPECT_TRUE(moved->objects[0].success) << moved->objects[0].stage << "/" << moved->objects[0].reason;
  std::string turned;
  for (const ActEvent& e : moved->events) {
    if (e.what == "base_rejected") turned += e.reason + "; ";
  }
  EXPECT_EQ(moved->objects[0].fetch_candidates, 1) << turned;
  std::string detail;
  for (const ActEvent& e : moved->events) {
    if (detail.empty() && e.stage == "fetch" && e.what == "base_pose") detail = e.reason;
  }
  EXPECT_NE(detail.find("moved"), std::string::npos) << detail;
  EXPECT_NE(detail.find("leg"), std::string::npos) << detail;
  spec.options.clear_max = 0;
  auto stuck = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills_, spec);
  ASSERT_TRUE(stuck.ok());
  std::string rejected;
  for (const ActEvent& e : stuck->events) {
    if (rejected.empty() && e.stage == "fetch" && e.what == "base_rejected") rejected = e.reason;
  }
  EXPECT_NE(rejected.find("leg"), std::string::npos) << "the first candidate: " << rejected;
  EXPECT_GT(stuck->objects[0].fetch_candidates, 1);
}


// A skill learned at the project's counter (0.90 m to 0.92 m) carries the cup from a table at
// 0.72 m to an island at 0.94 m: the travel posture clears the higher surface, the torso follows
// each surface's height from the demonstrations' (the skill says theirs) and the cup is lifted
// above the higher one. With neither the torso following (a skill file that does not say its
// surfaces' heights) nor the carry clearance, every delivery pose puts the gripper into the
// island's edge.
TEST_F(ActTest, ASkillFromTheCounterCarriesFromALowTableToAHigherIsland) {
  ASSERT_TRUE(skills_);
  auto world = LowTableHighIsland(*dir_ / "kitchen_16");
  ASSERT_TRUE(world.ok()) << world.error().message;
  ASSERT_NEAR(world->task->to.X_WF.translation().z() - world->task->from.X_WF.translation().z(), 0.22, 0.01);
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  TrialSpec spec;
  spec.seed = 3;
  spec.options.objects = {"cup"};
  auto t = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills_, spec);
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->objects.size(), 1u);
  EXPECT_TRUE(t->objects[0].success) << t->objects[0].stage << "/" << t->objects[0].reason;
  spec.options.carry_clearance = -1;  // the demonstration's lift only
  learn::SkillModel unknown = *skills_;
  for (learn::ObjectSkill& s : unknown.objects) {
    for (learn::GraspCandidate& g : s.grasps) g.surface = std::numeric_limits<double>::quiet_NaN();
    for (learn::PlaceCandidate& p : s.places) p.surface = std::numeric_limits<double>::quiet_NaN();
  }
  auto low = RunTrial(base->shared_robot(), base->mapping().profile(), *world, unknown, spec);
  ASSERT_TRUE(low.ok());
  EXPECT_FALSE(low->objects[0].success);
  EXPECT_EQ(low->objects[0].stage + "/" + low->objects[0].reason, "deliver/no_base_pose");
}

// Kitchen 15003: the cup comes from a shelf at 0.75 m and goes to a counter at 0.97 m. With the
// skill learned there, the higher lift is blocked by the shelf's board above, so the cup is lifted
// only as high as the people lifted it. Before the drive the robot draws it out from under the
// board and raises it over the counter's height. Carried lower, the cup is in the counter's edge
// at every base pose there.
TEST_F(ActTest, AnObjectLiftedLowUnderAShelfIsRaisedOverAHigherTargetBeforeTheDrive) {
  auto world = LowShelfHighCounter(*dir_ / "kitchen_15003");
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  auto skills = LearnInWorld(*base, *world, (*dir_ / "shelf.db").string(), {"cup"}, 4, 15001);
  ASSERT_TRUE(skills.ok()) << skills.error().message;
  int raised = 0, low_failed = 0;
  for (std::uint64_t run = 0; run < 4; ++run) {
    TrialSpec spec;
    spec.seed = 1500100000 + run;
    spec.options.objects = {"cup"};
    auto t = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(t.ok()) << t.error().message;
    ASSERT_EQ(t->objects.size(), 1u);
    EXPECT_TRUE(t->objects[0].success) << "run " << run << ": " << t->objects[0].stage << "/" << t->objects[0].reason;
    for (const auto& e : t->events) raised += e.what == "raised";
    spec.options.raise_carried = false;
    auto low = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(low.ok()) << low.error().message;
    low_failed += low->objects[0].stage + "/" + low->objects[0].reason == "deliver/no_base_pose";
  }
  EXPECT_GE(raised, 1);
  EXPECT_GE(low_failed, 1) << "carried as lifted, the cup is in the counter at every base pose";
}

// The IAI kitchen: the people stood as close to the island as the robot's base allows to put the
// bowl down near its end. There the arm that carries nothing, folded in front of the base, is in
// the island's front at every candidate of the skill; the robot steps back until it clears
// (ExecutorOptions::back_idle) and takes the first. Without the step it tries one candidate after
// another until one is moved back for its base.
TEST_F(ActTest, AnIdleArmInTheTargetsFrontHasTheBaseStepBackInsteadOfAnotherCandidate) {
  auto world = IaiKitchen();
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  auto skills = LearnInWorld(*base, *world, (*dir_ / "iai_bowl.db").string(), {"bowl"}, 10, 16001);
  ASSERT_TRUE(skills.ok()) << skills.error().message;
  int stepped = 0, first = 0, without = 0;
  for (std::uint64_t run = 1; run <= 2; ++run) {
    TrialSpec spec;
    spec.seed = 1600100000 + run;
    spec.options.objects = {"bowl"};
    auto t = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(t.ok()) << t.error().message;
    ASSERT_EQ(t->objects.size(), 1u);
    EXPECT_TRUE(t->objects[0].success) << "run " << run << ": " << t->objects[0].stage << "/" << t->objects[0].reason;
    first += t->objects[0].deliver_candidates == 1;
    for (const auto& e : t->events) {
      stepped += e.stage == "deliver" && e.what == "base_pose" && e.reason.find("m back, clear of l_") != std::string::npos;
    }
    spec.options.back_idle = false;
    auto no_step = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(no_step.ok()) << no_step.error().message;
    without += no_step->objects[0].deliver_candidates;
  }
  EXPECT_EQ(first, 2) << "the first candidate taken in both runs";
  EXPECT_GE(stepped, 1) << "the base stepped back for the left arm";
  EXPECT_GT(without, 2 * 3) << "without the step, more than 3 candidates per run";
}

// The IAI kitchen again: the cup put down close to the island's front, the spoon's fetch at the
// sink area needs the arm it does not use folded (beside the counter stands the oven's cabinet),
// and the fold is planned where the base stands, before the drive. After the delivery the base
// backs out until the fold would be clear there too (ExecutorOptions::back_out_folded); without
// that, the fold touches the island and candidate after candidate is turned away ("cannot fold").
TEST_F(ActTest, AfterADeliveryTheBaseBacksOutUntilTheNextFetchCanFoldItsIdleArm) {
  auto world = IaiKitchen();
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  // The evaluation's demonstration set of seed 1501 (deimos eval --seed-base 1500), its trials 1 and 3.
  auto skills = LearnInWorld(*base, *world, (*dir_ / "iai_1501.db").string(), {}, 10, 1501);
  ASSERT_TRUE(skills.ok()) << skills.error().message;
  auto spoon = [](const Trial& t) {
    for (const ObjectOutcome& o : t.objects) {
      if (o.object == "spoon") return o;
    }
    return ObjectOutcome{};
  };
  int with = 0, without = 0, cannot_fold = 0;
  for (std::uint64_t run : {1, 3}) {
    TrialSpec spec;
    spec.seed = 150100000 + run;
    auto t = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(t.ok()) << t.error().message;
    EXPECT_TRUE(spoon(*t).success) << "run " << run << ": " << spoon(*t).stage << "/" << spoon(*t).reason;
    // And most of its ticks sleep (sim::SimOptions::sleep): 80 and 82 % of them. It was 61 and
    // 65 % while the spoon resting beside the sink kept the physics awake with the solver's
    // angular accelerations, the base standing at a drawer handle while an arm worked did, and
    // bounding boxes within 5 cm counted as near.
    EXPECT_GT(t->slept, 0.7) << "run " << run;
    with += spoon(*t).fetch_candidates;
    spec.options.back_out_folded = false;
    auto stays = RunTrial(base->shared_robot(), base->mapping().profile(), *world, *skills, spec);
    ASSERT_TRUE(stays.ok()) << stays.error().message;
    without += spoon(*stays).fetch_candidates;
    for (const auto& e : stays->events) cannot_fold += e.what == "base_rejected" && e.reason.find("cannot fold") != std::string::npos;
  }
  EXPECT_LE(with, 2 * 3) << "at most 3 fetch candidates per run for the spoon";
  EXPECT_GT(without, with);
  EXPECT_GE(cannot_fold, 1);
}

// Grasps and places the demonstrations made with the torso at its bottom, at an island 0.22 m higher than
// the table the cup comes from: out of reach at that torso height from every base pose, the
// robot raises its torso (ExecutorOptions::torso_raises) and puts the cup down; not allowed to,
// it finds no base pose.
TEST_F(ActTest, ATorsoTooLowForAHighPlaceRisesToIt) {
  ASSERT_TRUE(skills_);
  auto world = LowTableHighIsland(*dir_ / "kitchen_16_torso");
  ASSERT_TRUE(world.ok()) << world.error().message;
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  learn::SkillModel low = *skills_;
  for (learn::ObjectSkill& s : low.objects) {
    for (learn::PlaceCandidate& p : s.places) p.torso -= 0.10;
  }
  TrialSpec spec;
  spec.seed = 3;
  spec.options.objects = {"cup"};
  spec.options.torso_raises = 0;
  auto stuck = RunTrial(base->shared_robot(), base->mapping().profile(), *world, low, spec);
  ASSERT_TRUE(stuck.ok()) << stuck.error().message;
  ASSERT_EQ(stuck->objects.size(), 1u);
  EXPECT_EQ(stuck->objects[0].stage + "/" + stuck->objects[0].reason, "deliver/no_base_pose");
  spec.options.torso_raises = 2;
  auto risen = RunTrial(base->shared_robot(), base->mapping().profile(), *world, low, spec);
  ASSERT_TRUE(risen.ok());
  EXPECT_TRUE(risen->objects[0].success) << risen->objects[0].stage << "/" << risen->objects[0].reason;
}

// Grasps the demonstrations made with the torso 0.10 m lower than they did: the cup out of
// reach at that torso height from every base pose, the robot raises its torso to take it
// (ExecutorOptions::fetch_torso_raises) and puts it on the island, touching nothing; not
// allowed to rise, it finds no base pose. (Whether the cup, lifted first by as much as the
// torso comes down at the island, would have gone into its edge otherwise is not shown here:
// the island is not low enough for that.)
TEST_F(ActTest, AGraspOutOfReachAtTheTorsosHeightRaisesItAndComesDownClear) {
  ASSERT_TRUE(skills_);
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  learn::SkillModel low = *skills_;
  for (learn::ObjectSkill& s : low.objects) {
    for (learn::GraspCandidate& g : s.grasps) g.torso -= 0.10;
  }
  TrialSpec spec;
  spec.seed = 3;
  spec.options.objects = {"cup"};
  spec.options.fetch_torso_raises = 0;
  auto stuck = RunTrial(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), low, spec);
  ASSERT_TRUE(stuck.ok()) << stuck.error().message;
  ASSERT_EQ(stuck->objects.size(), 1u);
  EXPECT_EQ(stuck->objects[0].stage + "/" + stuck->objects[0].reason, "fetch/no_base_pose");
  spec.options.fetch_torso_raises = 2;
  auto risen = RunTrial(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), low, spec);
  ASSERT_TRUE(risen.ok());
  EXPECT_TRUE(risen->objects[0].success) << risen->objects[0].stage << "/" << risen->objects[0].reason;
  EXPECT_EQ(risen->collisions, 0);
}

// A source higher than the target (a shelf at 0.99 m, a table at 0.76 m), two cups: once the
// first is on the table, the torso is at the table's height, and it must rise to the shelf's for
// the second. It rises before the drive, as for the first object: the base's path is checked
// with the robot as it stands, and a torso still low holds the idle arm at the shelf's edge (at
// 6b62cb2, which raised it during the drive, the second object's candidates were turned away
// with "the base's goal collides: l_upper_arm_link touches shelf0": 21 candidates here).
TEST_F(ActTest, ATorsoThatMustRiseForTheNextObjectRisesBeforeTheDrive) {
  ASSERT_TRUE(skills_);
  auto world = HighShelfLowTableTwoCups(*dir_ / "kitchen_12019");
  ASSERT_TRUE(world.ok()) << world.error().message;
  ASSERT_GT(world->task->from.X_WF.translation().z() - world->task->to.X_WF.translation().z(), 0.2);
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  learn::SkillModel two = *skills_;
  ASSERT_TRUE(two.Find("cup"));
  learn::ObjectSkill second = *two.Find("cup");
  second.object = "cup2";
  two.objects.push_back(second);
  TrialSpec spec;
  spec.seed = 3;
  spec.options.objects = {"cup", "cup2"};
  auto t = RunTrial(base->shared_robot(), base->mapping().profile(), *world, two, spec);
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->objects.size(), 2u);
  for (const ObjectOutcome& o : t->objects) {
    EXPECT_TRUE(o.success) << o.object << ": " << o.stage << "/" << o.reason;
    EXPECT_LE(o.fetch_candidates, 3) << o.object;
  }
}

}  // namespace
}  // namespace deimos::act
