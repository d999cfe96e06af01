// Episodes recorded from a session: every frame, poses that match the simulation, link poses
// derived by FK equal to the simulated ones, events in order; and a killed recorder.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <unistd.h>

#include "deimos/common/testing.h"
#include "deimos/session/test/kitchen.h"
#include "deimos/embody/script.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"

namespace deimos::session {
namespace {

namespace fs = std::filesystem;

using testing::KitchenSession;

// The same episode into a SQLite file and into a real PostgreSQL database.
class RecordingTest : public ::testing::TestWithParam<std::string> {};
INSTANTIATE_TEST_SUITE_P(Backends, RecordingTest, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

TEST_P(RecordingTest, TheRecordedEpisodeIsTheSimulatedOne) {
  auto session = KitchenSession();
  const std::string file = deimos::testing::StoreFor(GetParam(), "recording");
  ASSERT_FALSE(file.empty());
  auto store = record::OpenStore(file);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto recorder = record::Recorder::Start(std::move(store).value(), EpisodeInfoOf(*session, "cup to island", "test"));
  ASSERT_TRUE(recorder.ok());
  const model::RobotModel& robot = session->mapping().robot();
  // What the simulation had, every 50th tick: object poses and every link's pose in MuJoCo.
  std::map<std::int64_t, std::vector<RigidTransform>> links, objects;
  std::vector<record::EventRecord> events;
  testing::RecordScript(*session, "cup_to_island", **recorder, [&](const std::vector<record::EventRecord>& tick_events) {
    events.insert(events.end(), tick_events.begin(), tick_events.end());
    if (session->ticks() % 50 == 0) {
      for (int l = 0; l < robot.num_links(); ++l) links[session->ticks()].push_back(session->world().RobotLinkPose(l));
      for (int o = 0; o < 3; ++o) objects[session->ticks()].push_back(session->world().ObjectPose(o));
    }
  });
  ASSERT_TRUE((*recorder)->Finish(1).ok());
  recorder->reset();

  auto reopened = record::OpenStore(file);
  ASSERT_TRUE(reopened.ok());
  auto info = (*reopened)->Get(1);
  ASSERT_TRUE(info.ok());
  EXPECT_TRUE(info->complete);
  EXPECT_EQ(info->frames, session->ticks()) << "every frame";
  EXPECT_EQ(info->links.size(), static_cast<size_t>(robot.num_links()));
  auto frames = (*reopened)->Frames(1);
  ASSERT_TRUE(frames.ok());
  for (size_t i = 0; i < frames->size(); ++i) ASSERT_EQ((*frames)[i].tick, static_cast<std::int64_t>(i + 1)) << "no gaps";
  kinematics::KinematicsData fk(robot);
  double worst_link = 0, worst_object = 0;
  for (const auto& [tick, simulated] : links) {
    const record::Frame& f = (*frames)[tick - 1];
    const auto& b = f.base;
    kinematics::ForwardKinematics(robot, fk, f.q, MakeTransform(Eigen::Vector3d(b[0], b[1], b[2]), b[3], b[4], b[5], b[6]));
    for (int l = 0; l < robot.num_links(); ++l) {
      worst_link = std::max(worst_link, (fk.X_WL(l).translation() - simulated[l].translation()).norm());
      worst_link = std::max(worst_link, Eigen::AngleAxisd(fk.X_WL(l).linear().transpose() * simulated[l].linear()).angle());
    }
    for (int o = 0; o < 3; ++o) {
      const auto& p = f.objects[o];
      worst_object = std::max(worst_object, (Eigen::Vector3d(p[0], p[1], p[2]) - objects[tick][o].translation()).norm());
    }
  }
  EXPECT_LT(worst_link, 1e-9) << "link poses derived from the recorded configuration are the simulated ones";
  EXPECT_LT(worst_object, 1e-12);
  auto stored = (*reopened)->Events(1);
  ASSERT_TRUE(stored.ok());
  ASSERT_EQ(stored->size(), events.size());
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ((*stored)[i].kind, events[i].kind) << i;
    EXPECT_EQ((*stored)[i].subject, events[i].subject) << i;
    EXPECT_DOUBLE_EQ((*stored)[i].t, events[i].t) << i;
  }
  // What learning will need is there: who grasped what, and which surface held it.
  bool grasp = false, on_island = false;
  for (const auto& e : *stored) {
    if (e.kind == "grasp_begin") {
      const auto j = nlohmann::json::parse(e.json);
      EXPECT_EQ(j["palm_link"], "r_gripper_palm_link");
      ASSERT_EQ(j["object_in_palm"].size(), 7u) << "how it was held, for learning grasps";
      // The cup's frame (its base centre) is ahead of the palm: the rim was taken from above.
      EXPECT_GT(j["object_in_palm"][0].get<double>(), 0.1);
    }
    grasp = grasp || (e.kind == "grasp_begin" && e.subject == "cup" && e.other == "right");
    on_island = on_island || (e.kind == "support_begin" && e.subject == "cup" && e.other == "island");
  }
  EXPECT_TRUE(grasp);
  EXPECT_TRUE(on_island);
}

TEST(RecordingMetadataTest, ACalibratedPersonsEpisodeSaysTheBodyScaleTheirCalibrationSet) {
  // A 1.1 m child in the PR2 (standing eye height 1.78 m): the calibration scales their stage,
  // and what a recording keeps of it (the calibration_done event, the episode's calibration)
  // says by how much and about where, so the recorded input can be mapped as the robot was. A
  // 1.75 m person stays 1:1.
  for (const double height : {1.1, 1.75}) {
    auto session = KitchenSession();
    embody::VirtualPerson child;
    child.height = height;
    embody::ScriptedOperator op(child);
    op.Wait(0.3).Calibrate().Wait(0.2);
    nlohmann::json event;
    op.Run([&](const embody::OperatorInput& in) {
      session->Tick(in);
      for (const embody::Event& e : session->body_events()) {
        if (e.type == embody::EventType::kCalibrationDone) event = nlohmann::json::parse(session->ToJson(e));
      }
    });
    ASSERT_FALSE(event.is_null()) << "calibrated";
    const double expected = height < 1.5 ? session->mapping().standing_eye_height() / (0.936 * height) : 1.0;
    EXPECT_NEAR(event["body_scale"].get<double>(), expected, 0.01) << event;
    ASSERT_EQ(event["body_centre"].size(), 2u) << event;
    const nlohmann::json calibration = nlohmann::json::parse(EpisodeInfoOf(*session, "t", "test").calibration);
    EXPECT_EQ(calibration["body_scale"], event["body_scale"]) << calibration;
    EXPECT_EQ(calibration["body_centre"], event["body_centre"]) << calibration;
    EXPECT_NEAR(calibration["eye_height"].get<double>(), 0.936 * height, 0.01) << calibration;
  }
}

TEST(RecordingCrashTest, KillingTheRecorderLosesAtMostTheLastSecond) {
  const fs::path dir = deimos::testing::TempDir("recording_kill");
  const fs::path file = dir / "episodes.db", out = dir / "out.txt";
  const std::string sim = std::string(DEIMOS_BINARY) + " sim --realtime --record " + file.string() + " --script " +
                          (deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_to_island.json").string();
  // Start it, wait until it ticks, let it record 2 s, kill -9.
  // The shell reports how long it recorded: from the moment the header was seen (ticking has
  // begun) to the kill.
  const auto run = deimos::testing::RunCommand(
      "(" + sim + " > " + out.string() + " 2>&1 & pid=$!; for i in $(seq 200); do grep -q 'recording episode' " + out.string() +
      " && break; sleep 0.02; done; t0=$(date +%s.%N); sleep 2; kill -9 $pid; t1=$(date +%s.%N); wait $pid 2>/dev/null;"
      " echo killed $t0 $t1)");
  ASSERT_NE(run.out.find("killed"), std::string::npos) << run.out << run.err;
  double t0 = 0, t1 = 0;
  ASSERT_EQ(std::sscanf(run.out.c_str() + run.out.find("killed"), "killed %lf %lf", &t0, &t1), 2) << run.out;
  auto store = record::OpenSqliteStore(file);
  ASSERT_TRUE(store.ok()) << store.error().message << " (the file opens cleanly after the kill)";
  auto list = (*store)->List();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  const record::EpisodeInfo& e = (*list)[0];
  EXPECT_FALSE(e.complete) << "cut off, and marked so";
  auto frames = (*store)->Frames(e.id);
  ASSERT_TRUE(frames.ok());
  ASSERT_FALSE(frames->empty());
  EXPECT_GE(frames->back().t, 1.0);
  // Ticking began before the header was seen, so the recorded time is at least (t1 - t0) minus
  // what was lost.
  EXPECT_LE((t1 - t0) - frames->back().t, 1.0) << "recorded for " << t1 - t0 << " s, the last frame at " << frames->back().t << " s";
  for (size_t i = 0; i < frames->size(); ++i) ASSERT_EQ((*frames)[i].tick, static_cast<std::int64_t>(i + 1));
}

}  // namespace
}  // namespace deimos::session
