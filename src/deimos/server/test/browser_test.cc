// The web client in a real browser: headless Chromium (playwright-core) with an emulated Quest 3
// (iwer), against the real server in this process. web/test/browser.mjs drives the pages and
// measures; this test judges. It also makes the README's pictures (build/screenshots/, and
// docs/images/ with DEIMOS_UPDATE_SCREENSHOTS=1).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <functional>
#include <thread>

#include <nlohmann/json.hpp>

#include "deimos/common/testing.h"
#include "deimos/server/test/serving.h"
#include "deimos/embody/script.h"
#include "deimos/record/export.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/server/http_server.h"
#include "deimos/session/recording.h"

namespace deimos::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Serves the project's kitchen, recording into `db`, with the lobby's catalog, and runs
// web/test/SCRIPT against it in Chromium; returns the measurements the script prints as its
// last line (on failure, an object whose "errors" say why). `before(port)`, if given, prepares
// the server and returns more arguments for the script; `alongside(port, stop)` runs on a
// thread of its own while the script runs, until it returns or `stop` is set (the script ended).
using Before = std::function<std::string(unsigned short)>;
using Alongside = std::function<void(unsigned short, const std::atomic<bool>&)>;
json RunInChromium(const std::string& script, const fs::path& db, const Before& before = {}, const Alongside& alongside = {}) {
  const fs::path web = deimos::testing::SourceDir() / "web";
  auto failed = [](const std::string& why) { return json{{"errors", json::array({why})}}; };
  if (!fs::is_regular_file(web / "dist/lobby.html")) return failed("build the client first: node web/build.mjs (scripts/setup does)");
  auto session = testing::KitchenSession();
  if (!session) return failed("the kitchen session did not load");
  ServerOptions options;
  options.port = 0;
  options.web_root = web / "dist";
  options.record_db = db.string();
  options.catalog = testing::KitchenCatalog();  // the lobby's
  auto server = testing::CreateServer(std::move(session), options);
  if (!server.ok()) return failed(server.error().message);
  (*server)->Start();
  const unsigned short port = (*server)->port();
  const fs::path shots = fs::path(DEIMOS_BINARY_DIR) / "screenshots";
  const std::string url = "http://127.0.0.1:" + std::to_string(port);
  const std::string more = before ? " " + before(port) : "";
  std::atomic<bool> stop = false;
  std::thread beside;
  if (alongside) beside = std::thread([&] { alongside(port, stop); });
  const auto run = deimos::testing::RunCommand("cd " + web.string() + " && node test/" + script + " " + url + " " + shots.string() + more);
  stop = true;
  if (beside.joinable()) beside.join();
  (*server)->Stop();
  if (run.exit_code != 0) return failed(script + " exited with " + std::to_string(run.exit_code) + ": " + run.err);
  std::string out = run.out;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  const size_t line = out.find_last_of('\n');
  try {
    return json::parse(line == std::string::npos ? out : out.substr(line + 1));
  } catch (const json::exception&) {
    return failed(script + " printed no measurements: " + run.out + run.err);
  }
}

TEST(BrowserTest, DesktopHeadsetAndSpectatorInChromium) {
  const fs::path db = deimos::testing::TempDir("browser_test") / "episodes.db";
  const fs::path shots = fs::path(DEIMOS_BINARY_DIR) / "screenshots";
  json r = RunInChromium("browser.mjs", db);
  ASSERT_TRUE(r["errors"].empty()) << r["errors"].dump(2);

  // Before the first episode the page said the session is recorded, and sent nothing until the
  // person started.
  EXPECT_TRUE(r["notice"]["shown"].get<bool>());
  EXPECT_TRUE(r["notice"]["held"].get<bool>()) << "no input was applied while the notice was up";
  EXPECT_TRUE(r["notice"]["hidden_after"].get<bool>());
  EXPECT_NE(r["notice"]["text"].get<std::string>().find("This session is recorded"), std::string::npos);
  EXPECT_NE(r["notice"]["text"].get<std::string>().find("episodes.db"), std::string::npos) << "it names the store";
  // Desktop: W walked the base forward (it starts at x = 0.4 facing +x), U raised the right hand.
  // (The keys are held until the server's states show the move, or 20 s: a loaded machine renders
  // fewer frames, so a fixed hold would move the robot less.)
  const json& desk = r["desktop"];
  EXPECT_GT(desk["base_after"][0].get<double>() - desk["base_before"][0].get<double>(), 0.15);
  EXPECT_NEAR(desk["base_after"][1].get<double>(), 0.0, 0.02);
  EXPECT_GT(desk["right_target_after"][2].get<double>() - desk["right_target_before"][2].get<double>(), 0.05);
  EXPECT_TRUE(desk["right_attached"].get<bool>());
  EXPECT_LT(desk["right_error"].get<double>(), 0.02);
  // The mouse: pointer lock on click, a right-drag left and up moved the hand left and up, the
  // arm followed, the left button closed the gripper.
  EXPECT_TRUE(r["pointer_locked"].get<bool>());
  const json& mouse = r["mouse"];
  EXPECT_GT(mouse["target_after"][1].get<double>() - mouse["target_before"][1].get<double>(), 0.05);
  EXPECT_GT(mouse["target_after"][2].get<double>() - mouse["target_before"][2].get<double>(), 0.05);
  EXPECT_TRUE(mouse["attached"].get<bool>());
  EXPECT_LT(mouse["error"].get<double>(), 0.02) << mouse.dump();
  EXPECT_GT(mouse["gripper"].get<double>(), 0.95);

  // Headset: entered VR through the page's button; the right controller at a reachable point
  // (0.6 m ahead, 0.25 m right, 1 m up from where the person stands, the stage at the robot's
  // start): the arm converged, the palm within 1 cm.
  EXPECT_TRUE(r["entered_vr"].get<bool>());
  const json& reach = r["reach"];
  EXPECT_TRUE(reach["attached"].get<bool>());
  EXPECT_LT(reach["error"].get<double>(), 0.01);
  EXPECT_NEAR(reach["target"][0].get<double>(), 1.0, 0.005);
  EXPECT_NEAR(reach["target"][1].get<double>(), -0.25, 0.005);
  EXPECT_NEAR(reach["target"][2].get<double>(), 1.0, 0.005);
  // The trigger closes the gripper and opens it again.
  EXPECT_GT(r["squeeze"]["gripper"].get<double>(), 0.95);
  EXPECT_LT(r["open"]["gripper"].get<double>(), 0.05);
  // The controller stepped 4 cm sideways ten times: each time the drawn arm followed (its tip
  // moved, and went half-way, in frames after the step). The delays are printed, not judged: a
  // loaded machine renders and serves more slowly (docs/benchmarks.md has the figures).
  const json& steps = r["arm_delay"]["steps"];
  ASSERT_EQ(steps.size(), 10u);
  std::vector<double> first, half, first_frame;
  double frames = 0, span_ms = 0;
  for (const json& step : steps) {
    frames += step["frames"].get<double>();
    span_ms += step["span_ms"].get<double>();
    if (step["first_frame"].is_number()) first_frame.push_back(step["first_frame"].get<double>());
    ASSERT_FALSE(step["first_ms"].is_null()) << "the drawn arm did not move: " << step.dump();
    ASSERT_FALSE(step["half_ms"].is_null()) << "the drawn arm did not follow the step: " << step.dump();
    first.push_back(step["first_ms"].get<double>());
    half.push_back(step["half_ms"].get<double>());
  }
  std::sort(first.begin(), first.end());
  std::sort(first_frame.begin(), first_frame.end());
  std::sort(half.begin(), half.end());
  std::printf("controller step to the drawn arm: starts moving in frame %.0f after the step (p50; max %.0f), p50 %.1f ms "
              "(max %.1f), half-way p50 %.1f ms (max %.1f); drawn %.1f ms behind the newest state; %.1f frames per "
              "second rendered\n",
              first_frame[4], first_frame[9], first[4], first[9], half[4], half[9],
              r["arm_delay"]["draw_delay_ms"].get<double>(), 1000 * frames / std::max(1.0, span_ms));
  // To the counter, the cup by its rim, up: the cup rose with the hand, the spectator saw it.
  const json& grasp = r["grasp"];
  EXPECT_EQ(grasp["holding"], "cup");
  EXPECT_GT(grasp["cup_after"][2].get<double>() - grasp["cup_before"][2].get<double>(), 0.1);
  EXPECT_EQ(r["spectator"]["holding"], "cup");
  EXPECT_NEAR(r["spectator"]["cup"][2].get<double>(), grasp["cup_after"][2].get<double>(), 0.01);
  // The pictures show what they should: the cup in the person's view, the robot from outside.
  EXPECT_GT(r["pixels"]["first_person_cup_red"].get<int>(), 200) << "first person: the red cup in view";
  EXPECT_GT(r["pixels"]["spectator_robot"].get<int>(), 5000) << "spectator: the PR2 is in the picture";
  EXPECT_NE(r["hud"].get<std::string>().find("holding cup"), std::string::npos) << r["hud"];
  // The task as the simulation judges it: the cup is in the hand, nothing is in place yet.
  EXPECT_NE(r["hud"].get<std::string>().find("Set the breakfast table: 0 of 3 in place"), std::string::npos) << r["hud"];

  // Inside the headset: a brief squeeze of the right grip did nothing, holding it put a "mark"
  // into the episode being recorded, holding the left grip switched recording off. Brief and
  // held are by the page's clock over the frames that saw the grip (released as soon as one
  // frame had seen it: on a loaded machine even that can last a second, and then it marks).
  const json& vr = r["vr_recording"];
  ASSERT_TRUE(vr["before"].is_number()) << "recording while the headset drove: " << vr.dump();
  ASSERT_TRUE(vr["brief_ms"].is_number()) << vr.dump();
  const int brief_marks = vr["brief_ms"].get<double>() >= 1000 ? 1 : 0;
  EXPECT_EQ(vr["marks_after_brief"], brief_marks) << vr.dump();
  EXPECT_GE(vr["held_ms"].get<double>(), 1000) << vr.dump();
  EXPECT_EQ(vr["marks_after_hold"], brief_marks + 1) << vr.dump();
  EXPECT_GE(vr["left_held_ms"].get<double>(), 1000) << vr.dump();
  EXPECT_TRUE(vr["after"].is_null()) << vr.dump();
  EXPECT_NE(vr["hud"].get<std::string>().find("recording paused (hold the left grip resumes)"), std::string::npos) << vr["hud"];
  // A child (the headset at 1.0 m) recalibrated in the PR2: the stage scaled by the PR2's
  // standing eye height (1.78 m) over theirs, the view rendered from there, the HUD saying so.
  const json& body = r["body_scale"];
  ASSERT_TRUE(body["body"]["scale"].is_number()) << body.dump();
  const double k = body["body"]["scale"].get<double>();
  EXPECT_NEAR(k, 1.78, 0.03) << body.dump();
  ASSERT_TRUE(body["eye"].is_array()) << body.dump();
  EXPECT_NEAR(body["eye"][2].get<double>(), k * 1.0, 0.03) << "the view from the robot's standing eye height: " << body.dump();
  EXPECT_NE(body["hud"].get<std::string>().find("× your size"), std::string::npos) << body["hud"];
  auto store = record::OpenSqliteStore(db);
  ASSERT_TRUE(store.ok()) << store.error().message;
  const std::int64_t episode = vr["before"].get<std::int64_t>();
  auto info = (*store)->Get(episode);
  ASSERT_TRUE(info.ok()) << info.error().message;
  EXPECT_TRUE(info->complete);
  const std::vector<record::EventRecord> events = (*store)->Events(episode).value();
  int marks = 0, grasps = 0;
  for (const record::EventRecord& e : events) {
    if (e.kind == "annotation" && e.subject == "mark") ++marks;
    if (e.kind == "grasp_begin" && e.subject == "cup") ++grasps;
  }
  EXPECT_EQ(marks, brief_marks + 1) << "each mark the page sent is in the episode";
  EXPECT_EQ(grasps, 1) << "the headset's grasp of the cup is in the same episode";

  if (const char* update = std::getenv("DEIMOS_UPDATE_SCREENSHOTS"); update && std::string(update) == "1") {
    const fs::path images = deimos::testing::SourceDir() / "docs/images";
    fs::create_directories(images);
    for (const char* f : {"first_person.png", "spectator.png"}) {
      fs::copy_file(shots / f, images / f, fs::copy_options::overwrite_existing);
    }
  }
  // The lobby offered the kitchens' task cards, made a room for the second browser, which drove
  // its own robot (recorded, with its pseudonym) while the main room went on.
  const json& lobby = r["lobby"];
  ASSERT_TRUE(lobby.is_object()) << r.dump(1);
  EXPECT_EQ(lobby["listed"], json::array({"main"}));
  EXPECT_EQ(lobby["tasks"], json::array({"breakfast", "cup-in-drawer", "cup-to-island", "open-drawer"}));
  EXPECT_NE(lobby["url"].get<std::string>().find("room=r1&token="), std::string::npos) << lobby["url"];
  EXPECT_EQ(lobby["task"], "cup-to-island");
  EXPECT_TRUE(lobby["operator"].get<bool>());
  EXPECT_NE(lobby["hud"].get<std::string>().find("Put the cup on the island"), std::string::npos) << lobby["hud"];
  EXPECT_GT(lobby["main_went_on"].get<int>(), 90) << "the main room ticked on while the other was made and driven";
  EXPECT_EQ(lobby["rooms"]["rooms"].size(), 2u);
  auto recorded = record::OpenStore(db.string());
  ASSERT_TRUE(recorded.ok());
  auto listed = (*recorded)->List();
  ASSERT_TRUE(listed.ok());
  bool theirs = false;
  for (const record::EpisodeInfo& e : *listed) theirs |= e.player == "test-heron" && e.task == "cup-to-island";
  EXPECT_TRUE(theirs) << "the second room's episode, labelled with its task and the pseudonym";
}

// The issue's "done when": a newcomer opens the lobby, makes a "set the breakfast table" room, and
// does the whole task at the desk with keyboard and mouse (web/test/desk_breakfast.mjs) until the
// simulation judges it done; the episode is stored as a success with their pseudonym and is on
// the leaderboard, while a second browser drove the main room.
TEST(BrowserTest, TheWholeBreakfastAtTheDeskToAJudgedSuccess) {
  const fs::path db = deimos::testing::TempDir("desk_breakfast") / "episodes.db";
  json r = RunInChromium("desk_breakfast.mjs", db);
  ASSERT_TRUE(r["errors"].empty()) << r["errors"].dump(2) << "\nsteps: " << r["steps"].dump();
  EXPECT_EQ(r["task"], "breakfast");
  EXPECT_TRUE(r["pointer_locked"].get<bool>());
  // Each object was grasped by the hand that went for it and let go at its place.
  ASSERT_EQ(r["steps"].size(), 3u) << r.dump(1);
  for (const json& step : r["steps"]) EXPECT_GT(step["placed_at"].get<int>(), step["grasped_at"].get<int>()) << step;
  // The simulation judged the breakfast done: all three in place, the HUD says so.
  const json& done = r["done"];
  EXPECT_TRUE(done["task"]["done"].get<bool>());
  EXPECT_EQ(done["task"]["placed"], json::array({true, true, true}));
  EXPECT_NE(done["hud"].get<std::string>().find("Set the breakfast table: done in"), std::string::npos) << done["hud"];
  std::printf("the whole breakfast at the desk: %d ticks (%.0f s of the simulation's clock)\n", done["ticks"].get<int>(),
              done["ticks"].get<double>() / 90.0);
  // The second browser drove the main room meanwhile.
  EXPECT_TRUE(r["other"]["operator"].get<bool>());
  EXPECT_TRUE(r["other"]["room"].is_null()) << "the main room, by the old URL";
  EXPECT_GT(r["other"]["input_seq"].get<int>(), 100);
  // The store: a success, with the task, the pseudonym and a score; on the leaderboard.
  auto store = record::OpenStore(db.string());
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto listed = (*store)->List();
  ASSERT_TRUE(listed.ok()) << listed.error().message;
  int successes = 0;
  for (const record::EpisodeInfo& e : *listed) {
    if (e.player != "test-wren") continue;
    EXPECT_EQ(e.task, "breakfast");
    if (e.outcome != "success") continue;
    ++successes;
    const json score = json::parse(e.score);
    EXPECT_GT(score["seconds"].get<double>(), 10.0) << e.score;
  }
  EXPECT_EQ(successes, 1) << "one success episode for test-wren";
  ASSERT_TRUE(r["board"].is_array()) << r.dump(1);
  ASSERT_FALSE(r["board"].empty());
  EXPECT_EQ(r["board"][0]["player"], "test-wren");
  EXPECT_EQ(r["board"][0]["rank"], 1);
}

// "Put the cup in the drawer", watched by a spectator in Chromium (web/test/drawer.mjs) while the
// scripted person does it over the operator's WebSocket: the cup's ghost is a child of the
// drawer, so it slid out with the drawer and back in; the simulation judged the task done, the
// HUD said so, and the store holds the success.
TEST(BrowserTest, ASpectatorSeesTheCupsGhostMoveWithTheDrawerUntilTheTaskIsDone) {
  const fs::path db = deimos::testing::TempDir("browser_drawer") / "episodes.db";
  std::string room, token;
  json last;  // the operator's last state
  const Before make_room = [&](unsigned short port) {
    const json made = json::parse(testing::Post(port, "/api/rooms", R"({"task": "cup-in-drawer"})").body);
    room = made["room"]["id"];
    token = made["token"];
    return room + " " + token;
  };
  const Alongside drive = [&](unsigned short port, const std::atomic<bool>& stop) {
    testing::Client op(port, "/ws?room=" + room + "&role=operator&token=" + token);
    op.ReadType("welcome");
    op.Send(R"({"type":"player","name":"test-otter"})");
    // Waits for the spectator's page before the person starts (the page loads the models first).
    for (int i = 0; i < 2400 && !stop; ++i) {
      const json session = json::parse(testing::Get(port, "/api/session?room=" + room).body);
      if (session["spectators"].get<int>() > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::uint64_t seq = 0;
    last = testing::DriveScript(op, "cup_in_drawer", testing::KitchenCatalog()->worlds()[0].model->X_WB_start, seq);
    // Stays (the attempt ends when the operator leaves) until the page has seen the end.
    while (!stop) op.ReadType("state");
    op.Close();
  };
  json r = RunInChromium("drawer.mjs", db, make_room, drive);
  ASSERT_TRUE(r["errors"].empty()) << r["errors"].dump(2);
  ASSERT_TRUE(last["task"].is_object()) << last.dump();
  EXPECT_EQ(last["task"]["done"], true) << "the simulation judged it done: " << last["task"].dump();
  // The page drew the ghost in the open drawer, where the drawer had it: 0.15 m in from the
  // drawer's origin (x 1.45 shut, out by how far it is open), on its bottom (z 0.575).
  const json& open = r["open"];
  ASSERT_TRUE(open.is_object()) << r.dump(1);
  EXPECT_GT(open["q"].get<double>(), 0.3);
  EXPECT_TRUE(open["visible"].get<bool>()) << "not placed yet";
  EXPECT_NEAR(open["ghost"][0].get<double>(), 1.45 - open["q"].get<double>() - 0.15, 0.005);
  EXPECT_NEAR(open["ghost"][1].get<double>(), -0.05, 0.005);
  EXPECT_NEAR(open["ghost"][2].get<double>(), 0.575, 0.005);
  // Shut again, the cup in it: the ghost went back in with the drawer, and is hidden (placed).
  const json& shut = r["shut"];
  EXPECT_LT(shut["q"].get<double>(), 0.02);
  EXPECT_NEAR(shut["ghost"][0].get<double>(), 1.45 - shut["q"].get<double>() - 0.15, 0.005);
  EXPECT_GT(open["q"].get<double>() - shut["q"].get<double>(), 0.3);
  EXPECT_FALSE(shut["visible"].get<bool>());
  EXPECT_EQ(shut["task"]["placed"], json::array({true, true}));
  EXPECT_NE(shut["hud"].get<std::string>().find("Put the cup in the drawer: done in"), std::string::npos) << shut["hud"];
  // The store: the attempt is a success of the cup-in-drawer task, with its pseudonym.
  bool stored = false;
  for (int i = 0; i < 600 && !stored; ++i) {
    auto store = record::OpenStore(db.string());
    ASSERT_TRUE(store.ok()) << store.error().message;
    const std::vector<record::EpisodeInfo> listed = (*store)->List().value();
    for (const record::EpisodeInfo& e : listed) stored |= e.player == "test-otter" && e.task == "cup-in-drawer" && e.outcome == "success";
    if (!stored) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(stored) << "a success episode of cup-in-drawer for test-otter";
}

// The replay page: an episode recorded from the scripted cup run, served by the real server,
// scrubbed, played and plotted in Chromium; what it shows is what was recorded.
TEST(BrowserTest, TheReplayPageShowsTheRecordedEpisode) {
  const fs::path src = deimos::testing::SourceDir();
  ASSERT_TRUE(fs::is_regular_file(src / "web/dist/replay.html")) << "build the client first: node web/build.mjs";
  auto session = testing::KitchenSession();
  ASSERT_TRUE(session);
  const fs::path db = deimos::testing::TempDir("replay") / "episodes.db";
  {
    auto store = record::OpenSqliteStore(db);
    ASSERT_TRUE(store.ok());
    auto recorder = record::Recorder::Start(std::move(store).value(), EpisodeInfoOf(*session, "cup to island", "test"));
    testing::RecordScript(*session, "cup_to_island", **recorder);
    ASSERT_TRUE((*recorder)->Finish(1).ok());
  }
  session->Reset();
  ServerOptions options;
  options.port = 0;
  options.web_root = src / "web/dist";
  options.record_db = db.string();
  options.record = false;
  auto server = testing::CreateServer(std::move(session), options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  (*server)->Start();
  const fs::path shots = fs::path(DEIMOS_BINARY_DIR) / "screenshots";
  const std::string url = "http://127.0.0.1:" + std::to_string((*server)->port()) + "/replay.html?episode=1";
  const auto run = deimos::testing::RunCommand("cd " + (src / "web").string() + " && node test/replay.mjs '" + url + "' " + shots.string());
  (*server)->Stop();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::string out = run.out;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  json r;
  ASSERT_NO_THROW(r = json::parse(out.substr(out.find_last_of('\n') == std::string::npos ? 0 : out.find_last_of('\n') + 1)))
      << run.out << run.err;
  ASSERT_TRUE(r["errors"].empty()) << r["errors"].dump(2);
  ASSERT_TRUE(r.contains("loaded") && r.contains("play")) << run.out << run.err;
  auto store = record::OpenSqliteStore(db);
  const auto info = (*store)->Get(1).value();
  const auto frames = (*store)->Frames(1).value();
  const json& loaded = r["loaded"];
  EXPECT_EQ(loaded["error"], "");
  EXPECT_EQ(loaded["frames"], info.frames) << "every frame, loaded in chunks";
  EXPECT_EQ(loaded["events"], info.events);
  EXPECT_EQ(loaded["plots"], 3) << "joints, arms' IK status and gripper, object heights";
  // Scrubbed to the middle: the robot stands in the recorded configuration of that frame.
  const json& mid = r["scrubbed"];
  const size_t i = mid["index"].get<size_t>();
  EXPECT_EQ(i, static_cast<size_t>(info.frames - 1) / 2);
  EXPECT_EQ(mid["slider"], i);
  EXPECT_EQ(mid["tick"], frames[i].tick);
  EXPECT_EQ(mid["q"].get<std::vector<double>>(), frames[i].q);
  // The grasp in the event list: the time of the grasp, and the events before it marked.
  const json& grasp = r["at_grasp"];
  double grasp_t = 0;
  int before = 0;
  const std::vector<record::EventRecord> events = (*store)->Events(1).value();
  for (const auto& e : events) {
    if (e.kind == "grasp_begin" && grasp_t == 0) grasp_t = e.t;
  }
  const double shown = grasp["t"].get<double>();  // the first frame at or after the grasp
  for (const auto& e : events) before += e.t <= shown + 1e-9 ? 1 : 0;
  EXPECT_GE(shown, grasp_t);
  EXPECT_LT(shown, grasp_t + 1.0 / 90);
  EXPECT_EQ(grasp["past"], before);
  EXPECT_NE(grasp["time"].get<std::string>().find("right: attached"), std::string::npos) << grasp["time"];
  // The pick-and-place, listed as the server segments it; a click shows its start.
  const auto picks = record::ReadPickAndPlaces(**store, info, events).value();
  ASSERT_EQ(picks.size(), 1u);
  ASSERT_EQ(r["picks"].size(), 1u);
  EXPECT_EQ(r["picks"][0].get<std::string>().rfind("cup: sink_area → island, right gripper, ", 0), 0u) << r["picks"][0];
  EXPECT_GE(r["at_pick"]["t"].get<double>(), picks[0].grasp_start - 1e-9);
  EXPECT_LT(r["at_pick"]["t"].get<double>(), picks[0].grasp_start + 1.0 / 90);
  // Play at 2x for 30 of the page's animation frames: the episode advances by twice the page's
  // own clock over them (each frame's step capped at 0.1 s), and the frame shown is the one at
  // that time; judged by the page's clocks, so a busy machine cannot fail it.
  const json& play_from = r["play"]["before"];
  const json& play_to = r["play"]["after"];
  const double clock = play_to["play_clock"].get<double>() - play_from["play_clock"].get<double>();
  EXPECT_GE(play_to["play_frames"].get<int>() - play_from["play_frames"].get<int>(), 30);
  EXPECT_GT(clock, 0);
  EXPECT_NEAR(play_to["play_time"].get<double>() - play_from["play_time"].get<double>(), 2 * clock, 1e-6);
  EXPECT_NEAR(play_to["t"].get<double>() - play_from["t"].get<double>(), 2 * clock, 2.0 / 90) << "the frame shown follows the play time";
  EXPECT_GT(play_to["t"].get<double>(), play_from["t"].get<double>());
  EXPECT_TRUE(r["play"]["playing"].get<bool>());
  EXPECT_FALSE(r["paused"]["playing"].get<bool>());
  EXPECT_EQ(r["end"]["index"], info.frames - 1);
  EXPECT_NE(r["missing"].get<std::string>().find("no episode 999"), std::string::npos) << r["missing"];
  if (const char* update = std::getenv("DEIMOS_UPDATE_SCREENSHOTS"); update && std::string(update) == "1") {
    fs::copy_file(shots / "replay.png", src / "docs/images/replay.png", fs::copy_options::overwrite_existing);
  }
}

}  // namespace
}  // namespace deimos::server

namespace deimos::server {
namespace {

// The client type-checks, against protocol types that are what the protocol's schema says.
TEST(WebClientTest, TypeChecksAgainstTheProtocolSchema) {
  const std::string web = (deimos::testing::SourceDir() / "web").string();
  const auto stale = deimos::testing::RunCommand("cd " + web + " && node tools/schema-to-ts.mjs --check");
  EXPECT_EQ(stale.exit_code, 0) << stale.out << stale.err;
  const auto run = deimos::testing::RunCommand("cd " + web + " && node node_modules/typescript/bin/tsc -p tsconfig.json");
  EXPECT_EQ(run.exit_code, 0) << run.out << run.err;
}

}  // namespace
}  // namespace deimos::server
