// The SQLite episode store and the recorder: round trips, order, crash-safe commits, files
// that are not ours.
#include <gtest/gtest.h>

#include <fstream>
#include <sqlite3.h>
#include <thread>

#include "deimos/common/testing.h"
#include "deimos/record/store.h"

namespace deimos::record {
namespace {

namespace fs = std::filesystem;

EpisodeInfo Info() {
  EpisodeInfo i;
  i.robot = "pr2";
  i.world = "deimos_kitchen";
  i.task = "cup to island";
  i.dofs = {"a", "b", "c"};
  i.objects = {"cup"};
  i.arms = {"right"};
  i.furniture_dofs = {"drawer_joint"};
  i.started = 1000;
  return i;
}

Frame MakeFrame(int tick) {
  Frame f;
  f.tick = tick;
  f.t = tick / 90.0;
  f.input = std::vector<double>(37, 0.5 * tick);
  f.base = {0.1 * tick, 0, 0, 0, 0, 0, 1};
  f.q = {1.0 * tick, 2.0, -3.0};
  f.objects = {{1.4, -0.45, 0.9 + 0.001 * tick, 0, 0, 0, 1}};
  f.furniture_q = {0.01 * tick};
  ArmFrame a;
  a.attached = tick % 2 == 0;
  a.error = 0.001 * tick;
  a.target = {1, 2, 3, 0, 0, 0, 1};
  a.gripper = 0.5;
  a.holding = tick > 5 ? 0 : -1;
  f.arms = {a};
  return f;
}

TEST(StoreTest, AnEpisodeComesBackAsItWasWritten) {
  const fs::path file = deimos::testing::TempDir("store") / "episodes.db";
  auto store = OpenSqliteStore(file);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto id = (*store)->BeginEpisode(Info());
  ASSERT_TRUE(id.ok());
  std::vector<Frame> frames;
  for (int t = 0; t < 10; ++t) frames.push_back(MakeFrame(t));
  std::vector<EventRecord> events = {{0.1, "grasp_begin", "cup", "right", 0, "{}"}, {0.2, "grasp_end", "cup", "right", 0, "{}"}};
  ASSERT_TRUE((*store)->Append(*id, frames, events).ok());
  ASSERT_TRUE((*store)->EndEpisode(*id, 1013).ok());
  // Reopened from the file.
  store->reset();
  auto again = OpenSqliteStore(file);
  ASSERT_TRUE(again.ok());
  auto list = (*again)->List();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  const EpisodeInfo& i = (*list)[0];
  EXPECT_EQ(i.task, "cup to island");
  EXPECT_EQ(i.dofs, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(i.complete);
  EXPECT_EQ(i.frames, 10);
  EXPECT_EQ(i.events, 2);
  auto back = (*again)->Frames(*id);
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->size(), 10u);
  for (int t = 0; t < 10; ++t) {
    const Frame& f = (*back)[t];
    EXPECT_EQ(f.tick, t);
    EXPECT_EQ(f.q, frames[t].q);
    EXPECT_EQ(f.input, frames[t].input);
    EXPECT_EQ(f.base, frames[t].base);
    EXPECT_EQ(f.objects[0], frames[t].objects[0]);
    EXPECT_EQ(f.furniture_q, frames[t].furniture_q);
    EXPECT_EQ(f.arms[0].attached, frames[t].arms[0].attached);
    EXPECT_EQ(f.arms[0].holding, frames[t].arms[0].holding);
    EXPECT_EQ(f.arms[0].target, frames[t].arms[0].target);
  }
  auto ev = (*again)->Events(*id);
  ASSERT_EQ(ev->size(), 2u);
  EXPECT_EQ((*ev)[0].kind, "grasp_begin");
  EXPECT_EQ((*ev)[1].kind, "grasp_end");
  auto some = (*again)->Frames(*id, 3, 5);
  EXPECT_EQ(some->size(), 3u);
  EXPECT_GT((*again)->Bytes(*id), 10 * 50 * 8);
  ASSERT_TRUE((*again)->Delete(*id).ok());
  EXPECT_TRUE((*again)->List()->empty());
  EXPECT_EQ((*again)->Delete(*id).error().code, ErrorCode::kNotFound);
}

TEST(StoreTest, FramesThatDoNotFitTheEpisodeAreRefused) {
  auto store = OpenSqliteStore(deimos::testing::TempDir("store_bad") / "e.db");
  ASSERT_TRUE(store.ok());
  auto id = (*store)->BeginEpisode(Info());
  Frame f = MakeFrame(0);
  f.q.pop_back();
  Status s = (*store)->Append(*id, std::vector<Frame>{f}, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "episode 1, tick 0: the frame does not match the episode's DOFs, objects or arms");
  EpisodeInfo twice = Info();
  twice.dofs = {"a", "a"};
  EXPECT_FALSE((*store)->BeginEpisode(twice).ok());
}

TEST(StoreTest, FilesThatAreNotOursGiveAClearError) {
  const fs::path dir = deimos::testing::TempDir("store_foreign");
  std::ofstream(dir / "notes.db") << "these are my notes, not a database\n";
  auto text = OpenSqliteStore(dir / "notes.db");
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.error().message.rfind((dir / "notes.db").string() + ": not a Deimos episode database", 0), 0u)
      << text.error().message;
  sqlite3* db = nullptr;
  sqlite3_open((dir / "other.db").c_str(), &db);
  sqlite3_exec(db, "CREATE TABLE customers(name TEXT)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  auto foreign = OpenSqliteStore(dir / "other.db");
  ASSERT_FALSE(foreign.ok());
  EXPECT_EQ(foreign.error().message,
            (dir / "other.db").string() + ": a SQLite database, but not a Deimos episode store (it has 1 tables of something else)");
}

TEST(RecorderTest, EveryFrameAddedFromTheTickThreadIsWritten) {
  const fs::path file = deimos::testing::TempDir("recorder") / "e.db";
  auto store = OpenSqliteStore(file);
  auto recorder = Recorder::Start(std::move(store).value(), Info(), 0.05);
  ASSERT_TRUE(recorder.ok());
  for (int t = 0; t < 2000; ++t) {
    (*recorder)->Add(MakeFrame(t), t % 100 == 0 ? std::vector<EventRecord>{{t / 90.0, "tick100", "", "", 0, "{}"}}
                                                : std::vector<EventRecord>{});
    if (t % 200 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE((*recorder)->Finish(2000).ok());
  auto reopened = OpenSqliteStore(file);
  auto list = (*reopened)->List();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].frames, 2000);
  EXPECT_EQ((*list)[0].events, 20);
  EXPECT_TRUE((*list)[0].complete);
}

}  // namespace
}  // namespace deimos::record
