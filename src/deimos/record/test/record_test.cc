// The episode stores (SQLite and a real PostgreSQL server, the same tests) and the recorder:
// round trips, order, files and databases that are not ours, a database that goes away.
#include <gtest/gtest.h>
#include <regex>

#include <fstream>
#include <functional>
#include <mutex>
#include <numeric>
#include <sqlite3.h>

#include <nlohmann/json.hpp>
#include <thread>
#include <unistd.h>

#include "deimos/common/testing.h"
#include "deimos/record/recorder.h"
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

// One store per test: a SQLite file, or a fresh database in the test cluster.
class StoreTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::string Where(const std::string& name) { return deimos::testing::StoreFor(GetParam(), name); }
};

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

TEST_P(StoreTest, AnEpisodeComesBackAsItWasWritten) {
  const std::string file = Where("store");
  ASSERT_FALSE(file.empty());
  auto store = OpenStore(file);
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
  auto again = OpenStore(file);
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

TEST_P(StoreTest, AnOutcomeScoreAndPlayerComeBackAndOnlyKnownOutcomesGoIn) {
  const std::string where = Where("outcome");
  ASSERT_FALSE(where.empty());
  auto store = OpenStore(where);
  ASSERT_TRUE(store.ok()) << store.error().message;
  EpisodeInfo info = Info();
  info.player = "blue-heron";
  auto won = (*store)->BeginEpisode(info), left = (*store)->BeginEpisode(Info());
  ASSERT_TRUE(won.ok() && left.ok());
  EXPECT_NE((*store)->EndEpisode(*won, 1, "won", "{}").error().message.find("outcome: 'won' is not one"), std::string::npos);
  EXPECT_NE((*store)->EndEpisode(*won, 1, "success", "[1]").error().message.find("score: expected a JSON object"), std::string::npos);
  ASSERT_TRUE((*store)->EndEpisode(*won, 1, "success", R"({"seconds": 42.5, "detaches": 1})").ok());
  ASSERT_TRUE((*store)->EndEpisode(*left, 2).ok());
  store->reset();
  auto again = OpenStore(where);
  ASSERT_TRUE(again.ok());
  auto list = (*again)->List();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].player, "blue-heron");
  EXPECT_EQ((*list)[0].outcome, "success");
  EXPECT_EQ(nlohmann::json::parse((*list)[0].score)["seconds"], 42.5);
  EXPECT_EQ((*list)[1].player, "");
  EXPECT_EQ((*list)[1].outcome, "") << "not judged";
  EXPECT_EQ((*list)[1].score, "");
}

TEST(SqliteStoreTest, AFileOfTheFirstSchemaGainsTheOutcomeColumnsAndKeepsItsEpisodes) {
  const fs::path file = deimos::testing::TempDir("schema1") / "old.db";
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
    // The schema as Deimos wrote it before rooms (version 1), with one episode.
    const char* v1 =
        "PRAGMA application_id=1145392467; PRAGMA user_version=1;"
        "CREATE TABLE episodes(id INTEGER PRIMARY KEY, robot TEXT NOT NULL, profile TEXT, world TEXT NOT NULL, task TEXT,"
        " software TEXT, rate REAL, started REAL, ended REAL, complete INTEGER NOT NULL DEFAULT 0, calibration TEXT,"
        " dofs TEXT, links TEXT, objects TEXT, furniture_dofs TEXT, arms TEXT, robot_urdf TEXT);"
        "CREATE TABLE frames(episode INTEGER NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, tick INTEGER NOT NULL,"
        " t REAL NOT NULL, input BLOB, base BLOB, q BLOB, objects BLOB, furniture_q BLOB, arms BLOB, PRIMARY KEY(episode, tick));"
        "CREATE TABLE events(episode INTEGER NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, seq INTEGER NOT NULL,"
        " t REAL NOT NULL, kind TEXT NOT NULL, subject TEXT, other TEXT, value REAL, json TEXT, PRIMARY KEY(episode, seq))"
        " WITHOUT ROWID;"
        "INSERT INTO episodes VALUES(1, 'pr2', 'pr2.json', 'kitchen', 'breakfast', 'deimos 0.1', 90, 1000, 1010, 1, '',"
        " '[\"a\"]', '[]', '[]', '[]', '[]', 'pr2.urdf');";
    ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  auto store = OpenSqliteStore(file);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto list = (*store)->List();
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].task, "breakfast");
  EXPECT_EQ((*list)[0].outcome, "");
  EXPECT_EQ((*list)[0].world_hash, "") << "an old episode does not say its world's file";
  auto id = (*store)->BeginEpisode(Info());
  ASSERT_TRUE(id.ok());
  EXPECT_TRUE((*store)->EndEpisode(*id, 5, "unfinished", "{}").ok());
  EXPECT_EQ((*(*store)->List())[1].outcome, "unfinished");
}

// An episode says which world it was recorded in: the world file and its content hash come
// back as they were written (learning judges the episode in that world).
TEST_P(StoreTest, AnEpisodeKeepsItsWorldFileAndHash) {
  auto store = OpenStore(Where("store_world"));
  ASSERT_TRUE(store.ok()) << store.error().message;
  EpisodeInfo info = Info();
  info.world_file = "/labs/kitchen/kitchen.json";
  info.world_hash = "0123456789abcdef";
  auto id = (*store)->BeginEpisode(info);
  ASSERT_TRUE(id.ok()) << id.error().message;
  auto got = (*store)->Get(*id);
  ASSERT_TRUE(got.ok()) << got.error().message;
  EXPECT_EQ(got->world, "deimos_kitchen");
  EXPECT_EQ(got->world_file, "/labs/kitchen/kitchen.json");
  EXPECT_EQ(got->world_hash, "0123456789abcdef");
}

TEST_P(StoreTest, FramesThatDoNotFitTheEpisodeAreRefused) {
  auto store = OpenStore(Where("store_bad"));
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

TEST(SqliteStoreTest, FilesThatAreNotOursGiveAClearError) {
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

// A server's episode begins at whatever tick the server had reached: reading it in chunks and
// copying it must not assume ticks from 0.
TEST_P(StoreTest, EpisodesThatBeginLateAreReadAndCopiedWhole) {
  auto store = OpenStore(Where("store_late"));
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto id = (*store)->BeginEpisode(Info());
  std::vector<Frame> frames;
  for (int t = 100000; t < 102500; ++t) frames.push_back(MakeFrame(t));
  const std::vector<EventRecord> events = {{1.0, "grasp_begin", "cup", "right", 0, "{}"}};
  ASSERT_TRUE((*store)->Append(*id, frames, events).ok());
  EXPECT_EQ((*store)->Frames(*id, 0, INT64_MAX, 10).value().size(), 10u) << "the limit";
  std::vector<std::int64_t> seen;
  std::int64_t last_progress = 0;
  ASSERT_TRUE(ForEachFrame(**store, *id, [&](const Frame& f) {
                seen.push_back(f.tick);
                return Status{};
              }, [&](std::int64_t done) { last_progress = done; }).ok());
  ASSERT_EQ(seen.size(), 2500u);
  EXPECT_EQ(seen.front(), 100000);
  EXPECT_EQ(seen.back(), 102499);
  EXPECT_EQ(last_progress, 2500);
  auto copy = OpenSqliteStore(deimos::testing::TempDir("store_late_copy") / "copy.db");
  ASSERT_TRUE(copy.ok());
  auto to = (*copy)->BeginEpisode(Info());
  auto copied = AppendEpisode(**store, *id, **copy, *to);
  ASSERT_TRUE(copied.ok()) << copied.error().message;
  EXPECT_EQ(*copied, 2500);
  EXPECT_EQ((*copy)->Get(*to).value().frames, 2500);
  EXPECT_EQ((*copy)->Get(*to).value().events, 1);
}

TEST(SqliteStoreTest, ACorruptFileGivesAClearErrorNotACrash) {
  const fs::path dir = deimos::testing::TempDir("store_corrupt");
  const fs::path file = dir / "episodes.db";
  {
    auto store = OpenSqliteStore(file);
    ASSERT_TRUE(store.ok());
    auto id = (*store)->BeginEpisode(Info());
    std::vector<Frame> frames;
    for (int t = 0; t < 2000; ++t) frames.push_back(MakeFrame(t));
    ASSERT_TRUE((*store)->Append(*id, frames, {}).ok());
    ASSERT_TRUE((*store)->EndEpisode(*id, 1).ok());
  }
  // A disk that garbled pages in the middle of the file (the header and schema page intact).
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(file) / 2));
    const std::string junk(16384, '\x5a');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  auto store = OpenSqliteStore(file);
  std::string message;
  if (!store.ok()) {
    message = store.error().message;
  } else {
    auto frames = (*store)->Frames(1);
    if (!frames.ok()) message = frames.error().message;
  }
  ASSERT_FALSE(message.empty()) << "reading garbled pages must fail, not return garbage";
  EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
  EXPECT_NE(message.find("malformed"), std::string::npos) << message;
}

TEST_P(StoreTest, RecorderWritesEveryFrameAddedFromTheTickThread) {
  const std::string file = Where("recorder");
  auto store = OpenStore(file);
  ASSERT_TRUE(store.ok()) << store.error().message;
  RecorderOptions options;
  options.flush_seconds = 0.05;
  auto recorder = Recorder::Start(std::move(store).value(), Info(), options);
  ASSERT_TRUE(recorder.ok());
  for (int t = 0; t < 2000; ++t) {
    (*recorder)->Add(MakeFrame(t), t % 100 == 0 ? std::vector<EventRecord>{{t / 90.0, "tick100", "", "", 0, "{}"}}
                                                : std::vector<EventRecord>{});
    if (t % 200 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE((*recorder)->Finish(2000).ok());
  auto reopened = OpenStore(file);
  auto list = (*reopened)->List();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].frames, 2000);
  EXPECT_EQ((*list)[0].events, 20);
  EXPECT_TRUE((*list)[0].complete);
}

// A PostgreSQL database of schema 2 (before episodes said their world file and hash) gains the
// two columns when opened, keeps its episodes, and takes new ones with their world.
TEST(PostgresStoreTest, ADatabaseOfTheSecondSchemaGainsTheWorldColumnsAndKeepsItsEpisodes) {
  const std::string url = deimos::testing::PostgresDatabase("main", "t_schema2_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  const std::string v2 =
      "CREATE TABLE deimos_store(application TEXT NOT NULL, schema_version INTEGER NOT NULL);"
      "INSERT INTO deimos_store VALUES('deimos episodes', 2);"
      "CREATE TABLE episodes(id BIGSERIAL PRIMARY KEY, robot TEXT NOT NULL, profile TEXT, world TEXT NOT NULL, task TEXT,"
      " software TEXT, rate DOUBLE PRECISION, started DOUBLE PRECISION, ended DOUBLE PRECISION,"
      " complete BOOLEAN NOT NULL DEFAULT false, calibration TEXT, dofs TEXT, links TEXT, objects TEXT,"
      " furniture_dofs TEXT, arms TEXT, robot_urdf TEXT, player TEXT, outcome TEXT, score TEXT);"
      "CREATE TABLE frames(episode BIGINT NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, tick BIGINT NOT NULL,"
      " t DOUBLE PRECISION NOT NULL, input BYTEA, base BYTEA, q BYTEA, objects BYTEA, furniture_q BYTEA, arms BYTEA,"
      " PRIMARY KEY(episode, tick));"
      "CREATE TABLE events(episode BIGINT NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, seq BIGINT NOT NULL,"
      " t DOUBLE PRECISION NOT NULL, kind TEXT NOT NULL, subject TEXT, other TEXT, value DOUBLE PRECISION, json TEXT,"
      " PRIMARY KEY(episode, seq));"
      "INSERT INTO episodes(robot, profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,"
      " objects, furniture_dofs, arms, robot_urdf) VALUES('pr2', 'pr2.json', 'deimos_kitchen', 'breakfast', 'deimos 0.1', 90,"
      " 1000, 1010, true, '', '[\"a\"]', '[]', '[]', '[]', '[]', 'pr2.urdf');";
  ASSERT_EQ(deimos::testing::RunCommand("psql '" + url + "' -qc \"" + std::regex_replace(v2, std::regex("\""), "\\\"") + "\"").exit_code, 0);
  auto store = OpenStore(url);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto list = (*store)->List();
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].task, "breakfast");
  EXPECT_EQ((*list)[0].world_hash, "");
  EpisodeInfo info = Info();
  info.world_file = "/labs/kitchen.json";
  info.world_hash = "00000000deadbeef";
  auto id = (*store)->BeginEpisode(info);
  ASSERT_TRUE(id.ok()) << id.error().message;
  EXPECT_EQ((*(*store)->Get(*id)).world_hash, "00000000deadbeef");
  EXPECT_EQ(deimos::testing::RunCommand("psql '" + url + "' -tAc 'SELECT schema_version FROM deimos_store'").out, "3\n");
}

TEST(PostgresStoreTest, DatabasesThatAreNotOursAndServersThatAreNotThereGiveAClearError) {
  const std::string url = deimos::testing::PostgresDatabase("main", "t_foreign_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  ASSERT_EQ(deimos::testing::RunCommand("psql '" + url + "' -qc 'CREATE TABLE customers(name TEXT)'").exit_code, 0);
  auto foreign = OpenStore(url);
  ASSERT_FALSE(foreign.ok());
  EXPECT_EQ(foreign.error().message,
            url + ": a PostgreSQL database, but not a Deimos episode store (it has 1 tables of something else)");
  // Nothing listens there.
  const std::string nowhere = "postgresql://deimos@/deimos?host=" + deimos::testing::TempDir("pg_nowhere").string() + "&port=1";
  auto away = OpenStore(nowhere);
  ASSERT_FALSE(away.ok());
  EXPECT_EQ(away.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(away.error().message.rfind(nowhere + ": cannot connect: ", 0), 0u) << away.error().message;
  // A password in the URL never reaches a message.
  auto secret = OpenStore("postgresql://deimos:hunter2@/deimos?host=/nonexistent&port=1");
  ASSERT_FALSE(secret.ok());
  EXPECT_EQ(secret.error().message.find("hunter2"), std::string::npos) << secret.error().message;
}

TEST(PostgresStoreTest, ALostConnectionIsReestablishedWithoutWritingAFrameTwice) {
  const std::string url = deimos::testing::PostgresDatabase("main", "t_reconnect_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  auto store = OpenStore(url);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto id = (*store)->BeginEpisode(Info());
  std::vector<Frame> a, b;
  for (int t = 0; t < 10; ++t) a.push_back(MakeFrame(t));
  for (int t = 10; t < 20; ++t) b.push_back(MakeFrame(t));
  const std::vector<EventRecord> ea = {{0.05, "grasp_begin", "cup", "right", 0, "{}"}};
  const std::vector<EventRecord> eb = {{0.15, "grasp_end", "cup", "right", 0, "{}"}};
  ASSERT_TRUE((*store)->Append(*id, a, ea).ok());
  // The server ends this connection (as a restart or a network cut would).
  ASSERT_EQ(deimos::testing::RunCommand("psql '" + url + "' -qAt -c \"SELECT pg_terminate_backend(pid) FROM pg_stat_activity"
                                        " WHERE datname = current_database() AND pid <> pg_backend_pid()\"").exit_code, 0);
  // Sent again with frames the database already has, as after a commit whose answer was lost:
  // those are not written twice (the primary key would refuse them).
  std::vector<Frame> again = a;
  again.insert(again.end(), b.begin(), b.end());
  Status first = (*store)->Append(*id, again, eb);
  if (!first.ok()) {
    EXPECT_EQ(first.error().code, ErrorCode::kUnavailable) << first.error().message;
    Status retry = (*store)->Append(*id, again, eb);  // the recorder's retry
    ASSERT_TRUE(retry.ok()) << retry.error().message;
  }
  auto frames = (*store)->Frames(*id);
  ASSERT_TRUE(frames.ok()) << frames.error().message;
  ASSERT_EQ(frames->size(), 20u);
  for (int t = 0; t < 20; ++t) EXPECT_EQ((*frames)[t].tick, t);
  auto events = (*store)->Events(*id);
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[1].kind, "grasp_end");
}

// Feeds a recorder as a session does (90 frames per second of episode, faster than real time),
// calling `during` once after `at` frames.
void Feed(Recorder& r, int from, int to, int at = -1, const std::function<void()>& during = {}) {
  for (int t = from; t < to; ++t) {
    r.Add(MakeFrame(t), t % 30 == 0 ? std::vector<EventRecord>{{t / 90.0, "tick30", "", "", static_cast<double>(t), "{}"}}
                                    : std::vector<EventRecord>{});
    if (t == at && during) during();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

std::vector<std::int64_t> Ticks(EpisodeStore& store, std::int64_t episode) {
  std::vector<std::int64_t> ticks;
  auto frames = store.Frames(episode);
  EXPECT_TRUE(frames.ok()) << frames.error().message;
  if (frames.ok()) {
    for (const Frame& f : *frames) ticks.push_back(f.tick);
  }
  return ticks;
}

// What a recorder warned, collected from its writer thread.
struct Warnings {
  std::mutex mu;
  std::vector<std::string> list;
  // Options for a test: commits every 0.05 s, warnings here.
  RecorderOptions Options(double max_buffer_seconds = 120, const fs::path& spill = {}) {
    RecorderOptions o;
    o.flush_seconds = 0.05;
    o.max_buffer_seconds = max_buffer_seconds;
    o.spill = spill;
    o.warn = [this](const std::string& m) {
      std::lock_guard lock(mu);
      list.push_back(m);
    };
    return o;
  }
  std::vector<std::string> Get() {
    std::lock_guard lock(mu);
    return list;
  }
};

TEST(PostgresStoreTest, AServerStoppedMidEpisodeAndRestartedLosesNoFrame) {
  const std::string url = deimos::testing::PostgresDatabase("outage", "t_outage_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  auto store = OpenStore(url);
  ASSERT_TRUE(store.ok()) << store.error().message;
  Warnings warned;
  auto recorder = Recorder::Start(std::move(store).value(), Info(), warned.Options());
  ASSERT_TRUE(recorder.ok());
  bool buffered = false;
  Feed(**recorder, 0, 300, 100, [] { ASSERT_TRUE(deimos::testing::StopPostgres("outage")); });
  buffered = (*recorder)->status().state == RecorderStatus::State::kBuffering && (*recorder)->status().buffered > 0;
  ASSERT_TRUE(deimos::testing::StartPostgres("outage"));
  Feed(**recorder, 300, 400);
  ASSERT_TRUE((*recorder)->Finish(2000).ok());
  EXPECT_TRUE(buffered) << "the recorder should have been holding frames while the server was down";
  EXPECT_EQ((*recorder)->status().state, RecorderStatus::State::kRecording);
  {
    const std::vector<std::string> warnings = warned.Get();
    ASSERT_GE(warnings.size(), 2u);
    EXPECT_NE(warnings.front().find("buffering frames until it is back"), std::string::npos) << warnings.front();
    EXPECT_NE(warnings.back().find("is back after"), std::string::npos) << warnings.back();
    EXPECT_NE(warnings.back().find("none lost"), std::string::npos) << warnings.back();
  }
  auto reopened = OpenStore(url);
  ASSERT_TRUE(reopened.ok()) << reopened.error().message;
  auto list = (*reopened)->List().value();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_TRUE(list[0].complete);
  std::vector<std::int64_t> expected(400);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(Ticks(**reopened, list[0].id), expected);
  const auto events = (*reopened)->Events(list[0].id).value();
  ASSERT_EQ(events.size(), 14u);  // ticks 0, 30, ..., 390
  for (size_t k = 0; k < events.size(); ++k) EXPECT_EQ(events[k].value, 30.0 * k);
}

TEST(PostgresStoreTest, PastTheBoundTheEpisodeGoesOnInALocalFileWithAWarning) {
  const std::string url = deimos::testing::PostgresDatabase("outage", "t_spill_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  auto store = OpenStore(url);
  ASSERT_TRUE(store.ok()) << store.error().message;
  const fs::path spill = deimos::testing::TempDir("pg_spill") / "spill.db";
  Warnings warned;
  auto recorder = Recorder::Start(std::move(store).value(), Info(), warned.Options(0.5, spill));
  ASSERT_TRUE(recorder.ok());
  Feed(**recorder, 0, 400, 100, [] { ASSERT_TRUE(deimos::testing::StopPostgres("outage")); });
  ASSERT_TRUE((*recorder)->Finish(2000).ok());
  ASSERT_TRUE(deimos::testing::StartPostgres("outage"));
  EXPECT_EQ((*recorder)->status().state, RecorderStatus::State::kSpilled);
  {
    const std::vector<std::string> warnings = warned.Get();
    ASSERT_GE(warnings.size(), 2u);
    EXPECT_NE(warnings[1].find("goes to " + spill.string()), std::string::npos) << warnings[1];
    EXPECT_NE(warnings[1].find("by itself if that returns before the episode ends"), std::string::npos) << warnings[1];
    // Still away at the end: the command that brings it back into the cut-off episode.
    EXPECT_NE(warnings.back().find("deimos episodes --db " + spill.string() + " copy 1 --to " + url + " --into 1"),
              std::string::npos)
        << warnings.back();
  }
  // The database has the frames up to the outage (cut off), the file the rest: every frame once.
  auto db = OpenStore(url);
  ASSERT_TRUE(db.ok()) << db.error().message;
  auto local = OpenStore(spill.string());
  ASSERT_TRUE(local.ok()) << local.error().message;
  const auto db_list = (*db)->List().value();
  const auto local_list = (*local)->List().value();
  ASSERT_EQ(db_list.size(), 1u);
  ASSERT_EQ(local_list.size(), 1u);
  EXPECT_FALSE(db_list[0].complete);
  EXPECT_TRUE(local_list[0].complete);
  EXPECT_NE(local_list[0].task.find("[continued from " + url + " episode 1]"), std::string::npos) << local_list[0].task;
  std::vector<std::int64_t> ticks = Ticks(**db, db_list[0].id);
  EXPECT_GE(ticks.size(), 90u);
  const std::vector<std::int64_t> rest = Ticks(**local, local_list[0].id);
  ticks.insert(ticks.end(), rest.begin(), rest.end());
  std::vector<std::int64_t> expected(400);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(ticks, expected);
  EXPECT_EQ((*db)->Events(1).value().size() + (*local)->Events(1).value().size(), 14u);
}

TEST(PostgresStoreTest, ASpilledEpisodeGoesBackIntoTheDatabaseWhenItReturnsBeforeTheEnd) {
  const std::string url = deimos::testing::PostgresDatabase("outage", "t_merge_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  auto store = OpenStore(url);
  ASSERT_TRUE(store.ok()) << store.error().message;
  const fs::path spill = deimos::testing::TempDir("pg_merge") / "spill.db";
  Warnings warned;
  auto recorder = Recorder::Start(std::move(store).value(), Info(), warned.Options(0.5, spill));
  ASSERT_TRUE(recorder.ok());
  Feed(**recorder, 0, 300, 100, [] { ASSERT_TRUE(deimos::testing::StopPostgres("outage")); });
  EXPECT_EQ((*recorder)->status().state, RecorderStatus::State::kSpilled);
  ASSERT_TRUE(deimos::testing::StartPostgres("outage"));
  Feed(**recorder, 300, 400);
  ASSERT_TRUE((*recorder)->Finish(2000).ok());
  {
    const std::vector<std::string> warnings = warned.Get();
    ASSERT_FALSE(warnings.empty());
    EXPECT_NE(warnings.back().find("spilled frames are in episode 1 again, which is complete"), std::string::npos)
        << warnings.back();
  }
  EXPECT_FALSE(fs::exists(spill)) << "merged back, the spill file is gone";
  auto db = OpenStore(url);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const auto list = (*db)->List().value();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_TRUE(list[0].complete);
  std::vector<std::int64_t> expected(400);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(Ticks(**db, 1), expected);
  const auto events = (*db)->Events(1).value();
  ASSERT_EQ(events.size(), 14u);
  for (size_t k = 0; k < events.size(); ++k) EXPECT_EQ(events[k].value, 30.0 * k) << "in order";
}

TEST(PostgresStoreTest, ARecorderOpenedWhileTheServerIsDownWritesEverythingOnceItIsUp) {
  const std::string url = deimos::testing::PostgresDatabase("outage", "t_late_" + std::to_string(::getpid()));
  ASSERT_FALSE(url.empty());
  ASSERT_TRUE(deimos::testing::StopPostgres("outage"));
  RecorderOptions options;
  options.flush_seconds = 0.05;
  options.warn = [](const std::string&) {};
  auto recorder = Recorder::Open(url, Info(), options);  // returns at once: the writer connects
  Feed(*recorder, 0, 100);
  EXPECT_EQ(recorder->episode(), 0);
  EXPECT_EQ(recorder->status().state, RecorderStatus::State::kBuffering);
  ASSERT_TRUE(deimos::testing::StartPostgres("outage"));
  Feed(*recorder, 100, 200);
  ASSERT_TRUE(recorder->Finish(2000).ok());
  EXPECT_EQ(recorder->episode(), 1);
  auto db = OpenStore(url);
  ASSERT_TRUE(db.ok()) << db.error().message;
  std::vector<std::int64_t> expected(200);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(Ticks(**db, 1), expected);
}

}  // namespace
}  // namespace deimos::record

// Store rows are untrusted input: a file edited by another program, a damaged row, a file from a
// newer Deimos. Each gives an error naming the file, the episode and the column; none crashes.
namespace deimos::record {
namespace {

class DamagedRowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    file_ = deimos::testing::TempDir("store_damaged") / "episodes.db";
    auto store = OpenSqliteStore(file_);
    ASSERT_TRUE(store.ok());
    auto id = (*store)->BeginEpisode(Info());
    ASSERT_TRUE(id.ok());
    std::vector<Frame> frames;
    for (int t = 0; t < 10; ++t) frames.push_back(MakeFrame(t));
    ASSERT_TRUE((*store)->Append(*id, frames, {}).ok());
    ASSERT_TRUE((*store)->EndEpisode(*id, 1).ok());
  }
  // Runs SQL on the file as another program would.
  void Sql(const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file_.c_str(), &db), SQLITE_OK);
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK) << (error ? error : "");
    sqlite3_free(error);
    sqlite3_close(db);
  }
  std::string ListError() {
    auto store = OpenSqliteStore(file_);
    if (!store.ok()) return store.error().message;
    auto list = (*store)->List();
    return list.ok() ? std::string() : list.error().message;
  }
  std::string FramesError() {
    auto store = OpenSqliteStore(file_);
    if (!store.ok()) return store.error().message;
    auto frames = (*store)->Frames(1);
    return frames.ok() ? std::string() : frames.error().message;
  }
  fs::path file_;
};

TEST_F(DamagedRowTest, TextThatIsNotUtf8) {
  Sql("UPDATE episodes SET task = CAST(X'6375702074FF6F' AS TEXT)");  // "cup t\xFFo"
  EXPECT_EQ(ListError(), file_.string() + ": episode 1, column task: not valid UTF-8 (byte 0xFF at offset 5)");
}

TEST_F(DamagedRowTest, ANumberThatIsNotANumber) {
  Sql("UPDATE episodes SET rate = NULL");
  EXPECT_EQ(ListError(), file_.string() + ": episode 1, column rate: not a finite number");
}

TEST_F(DamagedRowTest, ANameListThatIsNotOne) {
  Sql("UPDATE episodes SET dofs = '{\"a\": 1}'");
  EXPECT_EQ(ListError(), file_.string() + ": episode 1, column dofs: expected a JSON array of names");
}

TEST_F(DamagedRowTest, ATruncatedFrameBlob) {
  Sql("UPDATE frames SET q = substr(q, 1, 20) WHERE tick = 4");
  EXPECT_EQ(FramesError(), file_.string() + ": episode 1, tick 4: q: 20 bytes, not a whole number of doubles (truncated?)");
}

TEST_F(DamagedRowTest, AResizedFrameBlob) {
  Sql("UPDATE frames SET q = substr(q, 1, 16) WHERE tick = 7");  // two joints where the episode has three
  EXPECT_EQ(FramesError(), file_.string() + ": episode 1, tick 7: q: 2 entries where the episode has 3");
}

TEST_F(DamagedRowTest, ANaNInAFrame) {
  // A NaN double (0x7FF8000000000000, little-endian) in place of the base's x.
  Sql("UPDATE frames SET base = X'000000000000F87F' || substr(base, 9) WHERE tick = 2");
  EXPECT_EQ(FramesError(), file_.string() + ": episode 1, tick 2: base[0] is not a finite number");
}

TEST_F(DamagedRowTest, AMissingColumn) {
  Sql("ALTER TABLE episodes DROP COLUMN software");
  const std::string error = ListError();
  EXPECT_EQ(error.rfind(file_.string() + ": listing the episodes: ", 0), 0u) << error;
  EXPECT_NE(error.find("no such column: software"), std::string::npos) << error;
}

TEST_F(DamagedRowTest, AFileFromANewerSchema) {
  Sql("PRAGMA user_version = 99");
  EXPECT_EQ(ListError().rfind(file_.string() + ": written by a newer Deimos (schema 99", 0), 0u) << ListError();
}

}  // namespace
}  // namespace deimos::record
