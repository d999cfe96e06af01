// The SQLite episode store: one file, the default (docs/recording.md).
#include "deimos/record/store.h"

#include "deimos/record/codec.h"

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <map>
#include <optional>
#include <set>


namespace deimos::record {

namespace {

using nlohmann::json;
constexpr int kApplicationId = 0x44454D53;  // "DEMS"
using codec::kSchemaVersion;

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) { rc_ = sqlite3_prepare_v2(db, sql, -1, &s_, nullptr); }
  ~Statement() { sqlite3_finalize(s_); }
  bool ok() const { return rc_ == SQLITE_OK; }
  sqlite3_stmt* get() { return s_; }
  void Reset() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }

 private:
  sqlite3_stmt* s_ = nullptr;
  int rc_ = SQLITE_ERROR;
};

class SqliteStore : public EpisodeStore {
 public:
  ~SqliteStore() override {
    if (db_) sqlite3_close_v2(db_);
  }

  static Result<std::unique_ptr<EpisodeStore>> Open(const std::filesystem::path& path) {
    auto store = std::unique_ptr<SqliteStore>(new SqliteStore());
    store->file_ = path.string();
    if (sqlite3_open_v2(store->file_.c_str(), &store->db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
      return Error{ErrorCode::kIo, store->file_ + ": cannot open: " + sqlite3_errmsg(store->db_)};
    }
    sqlite3_busy_timeout(store->db_, 5000);
    // Whose file is it?
    int app = 0, version = 0, tables = 0;
    {
      Statement s(store->db_, "PRAGMA application_id");
      if (!s.ok() || sqlite3_step(s.get()) != SQLITE_ROW) {
        return InvalidInput(store->file_ + ": not a Deimos episode database (" + sqlite3_errmsg(store->db_) + ")");
      }
      app = sqlite3_column_int(s.get(), 0);
    }
    {
      Statement s(store->db_, "PRAGMA user_version");
      if (s.ok() && sqlite3_step(s.get()) == SQLITE_ROW) version = sqlite3_column_int(s.get(), 0);
      Statement t(store->db_, "SELECT count(*) FROM sqlite_master");
      if (t.ok() && sqlite3_step(t.get()) == SQLITE_ROW) tables = sqlite3_column_int(t.get(), 0);
    }
    if (tables > 0 && app != kApplicationId) {
      return InvalidInput(store->file_ + ": a SQLite database, but not a Deimos episode store (it has " +
                          std::to_string(tables) + " tables of something else)");
    }
    if (app == kApplicationId && version > kSchemaVersion) {
      return InvalidInput(store->file_ + ": written by a newer Deimos (schema " + std::to_string(version) +
                          "; this one reads up to " + std::to_string(kSchemaVersion) + ")");
    }
    if (auto s = store->Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;"); !s.ok()) {
      return s.error();
    }
    if (tables == 0) {
      auto s = store->Exec(
          "PRAGMA application_id=1145392467; PRAGMA user_version=3;"
          "CREATE TABLE episodes(id INTEGER PRIMARY KEY, robot TEXT NOT NULL, profile TEXT, world TEXT NOT NULL, task TEXT,"
          " software TEXT, rate REAL, started REAL, ended REAL, complete INTEGER NOT NULL DEFAULT 0, calibration TEXT,"
          " dofs TEXT, links TEXT, objects TEXT, furniture_dofs TEXT, arms TEXT, robot_urdf TEXT,"
          " player TEXT, outcome TEXT, score TEXT, world_file TEXT, world_hash TEXT);"
          "CREATE INDEX episodes_by_task ON episodes(task, outcome);"
          "CREATE TABLE frames(episode INTEGER NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, tick INTEGER NOT NULL,"
          " t REAL NOT NULL, input BLOB, base BLOB, q BLOB, objects BLOB, furniture_q BLOB, arms BLOB,"
          " PRIMARY KEY(episode, tick));"
          "CREATE INDEX frames_by_time ON frames(episode, t);"
          "CREATE TABLE events(episode INTEGER NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, seq INTEGER NOT NULL,"
          " t REAL NOT NULL, kind TEXT NOT NULL, subject TEXT, other TEXT, value REAL, json TEXT, PRIMARY KEY(episode, seq))"
          " WITHOUT ROWID;"
          "CREATE INDEX events_by_time ON events(episode, t);"
          "CREATE INDEX events_by_subject ON events(episode, subject, t);"
          "CREATE INDEX events_by_kind ON events(episode, kind, t);");
      if (!s.ok()) return s.error();
    } else {
      if (version < 2) {  // schema 1 (before rooms): the columns of the task game
        auto s = store->Exec(
            "BEGIN; ALTER TABLE episodes ADD COLUMN player TEXT; ALTER TABLE episodes ADD COLUMN outcome TEXT;"
            " ALTER TABLE episodes ADD COLUMN score TEXT; CREATE INDEX episodes_by_task ON episodes(task, outcome);"
            " PRAGMA user_version=2; COMMIT;");
        if (!s.ok()) return s.error();
      }
      if (version < 3) {  // schema 2: which world an episode was recorded in
        auto s = store->Exec(
            "BEGIN; ALTER TABLE episodes ADD COLUMN world_file TEXT; ALTER TABLE episodes ADD COLUMN world_hash TEXT;"
            " PRAGMA user_version=3; COMMIT;");
        if (!s.ok()) return s.error();
      }
    }
    return std::unique_ptr<EpisodeStore>(std::move(store));
  }

  std::string Where() const override { return file_; }

  std::int64_t Bytes(std::int64_t episode) override {
    Statement s(db_,
                "SELECT coalesce(sum(length(input) + length(base) + length(q) + length(objects) + length(furniture_q) +"
                " length(arms) + 24), 0) FROM frames WHERE episode = ?");
    sqlite3_bind_int64(s.get(), 1, episode);
    std::int64_t bytes = sqlite3_step(s.get()) == SQLITE_ROW ? sqlite3_column_int64(s.get(), 0) : 0;
    Statement e(db_, "SELECT coalesce(sum(length(json) + 40), 0) FROM events WHERE episode = ?");
    sqlite3_bind_int64(e.get(), 1, episode);
    if (sqlite3_step(e.get()) == SQLITE_ROW) bytes += sqlite3_column_int64(e.get(), 0);
    return bytes;
  }

 private:
  SqliteStore() = default;

  Status Exec(const char* sql) {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      Error e{ErrorCode::kIo, file_ + ": " + (message ? message : sqlite3_errmsg(db_))};
      sqlite3_free(message);
      return e;
    }
    return {};
  }
  Error Fail(const char* what) { return Error{ErrorCode::kIo, file_ + ": " + what + ": " + sqlite3_errmsg(db_)}; }

  Result<std::int64_t> DoBegin(const EpisodeInfo& info) override {
    Statement s(db_,
                "INSERT INTO episodes(robot, profile, world, task, software, rate, started, ended, complete, calibration,"
                " dofs, links, objects, furniture_dofs, arms, robot_urdf, player, world_file, world_hash)"
                " VALUES(?,?,?,?,?,?,?,0,0,?,?,?,?,?,?,?,?,?,?)");
    if (!s.ok()) return Fail("preparing the episode");
    int k = 1;
    auto text = [&](const std::string& v) { sqlite3_bind_text(s.get(), k++, v.c_str(), -1, SQLITE_TRANSIENT); };
    text(info.robot);
    text(info.profile);
    text(info.world);
    text(info.task);
    text(info.software);
    sqlite3_bind_double(s.get(), k++, info.rate);
    sqlite3_bind_double(s.get(), k++, info.started);
    text(info.calibration);
    for (const auto* names : {&info.dofs, &info.links, &info.objects, &info.furniture_dofs, &info.arms}) {
      text(codec::NamesJson(*names));
    }
    text(info.robot_urdf);
    text(info.player);
    text(info.world_file);
    text(info.world_hash);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Fail("starting an episode");
    return sqlite3_last_insert_rowid(db_);
  }

  Status DoAppend(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) override {
    if (auto s = Exec("BEGIN"); !s.ok()) return s;
    Statement f(db_, "INSERT OR REPLACE INTO frames VALUES(?,?,?,?,?,?,?,?,?)");
    Statement e(db_, "INSERT INTO events VALUES(?,?,?,?,?,?,?,?)");
    if (!f.ok() || !e.ok()) return Fail("preparing the frames");
    std::vector<double> buffer;
    auto blob = [&](int column, const std::vector<double>& v) {
      sqlite3_bind_blob(f.get(), column, v.data(), static_cast<int>(v.size() * sizeof(double)), SQLITE_TRANSIENT);
    };
    for (const Frame& fr : frames) {
      f.Reset();
      sqlite3_bind_int64(f.get(), 1, episode);
      sqlite3_bind_int64(f.get(), 2, fr.tick);
      sqlite3_bind_double(f.get(), 3, fr.t);
      blob(4, fr.input);
      buffer.assign(fr.base.begin(), fr.base.end());
      blob(5, buffer);
      blob(6, fr.q);
      blob(7, codec::PackPoses(fr.objects));
      blob(8, fr.furniture_q);
      blob(9, codec::PackArms(fr.arms));
      if (sqlite3_step(f.get()) != SQLITE_DONE) {
        (void)Exec("ROLLBACK");
        return Fail("writing a frame");
      }
    }
    std::int64_t seq = next_seq_[episode];
    if (seq == 0) {
      Statement m(db_, "SELECT coalesce(max(seq) + 1, 0) FROM events WHERE episode = ?");
      sqlite3_bind_int64(m.get(), 1, episode);
      if (sqlite3_step(m.get()) == SQLITE_ROW) seq = sqlite3_column_int64(m.get(), 0);
    }
    for (const EventRecord& ev : events) {
      e.Reset();
      sqlite3_bind_int64(e.get(), 1, episode);
      sqlite3_bind_int64(e.get(), 2, seq++);
      sqlite3_bind_double(e.get(), 3, ev.t);
      sqlite3_bind_text(e.get(), 4, ev.kind.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(e.get(), 5, ev.subject.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(e.get(), 6, ev.other.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_double(e.get(), 7, ev.value);
      sqlite3_bind_text(e.get(), 8, ev.json.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(e.get()) != SQLITE_DONE) {
        (void)Exec("ROLLBACK");
        return Fail("writing an event");
      }
    }
    next_seq_[episode] = seq;
    return Exec("COMMIT");
  }

  Status DoEnd(std::int64_t episode, double ended, const std::string& outcome, const std::string& score) override {
    Statement s(db_, "UPDATE episodes SET ended = ?, complete = 1, outcome = ?, score = ? WHERE id = ?");
    sqlite3_bind_double(s.get(), 1, ended);
    auto text_or_null = [&](int k, const std::string& v) {
      if (v.empty()) {
        sqlite3_bind_null(s.get(), k);
      } else {
        sqlite3_bind_text(s.get(), k, v.c_str(), -1, SQLITE_TRANSIENT);
      }
    };
    text_or_null(2, outcome);
    text_or_null(3, score);
    sqlite3_bind_int64(s.get(), 4, episode);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Fail("ending the episode");
    if (sqlite3_changes(db_) == 0) return NotFound(file_ + ": no episode " + std::to_string(episode));
    return {};
  }

  Result<std::vector<EpisodeInfo>> DoList() override {
    Statement s(db_,
                "SELECT id, robot, profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,"
                " objects, furniture_dofs, arms, robot_urdf,"
                " (SELECT count(*) FROM frames f WHERE f.episode = e.id), (SELECT count(*) FROM events v WHERE v.episode = e.id),"
                " (SELECT max(t) FROM frames f WHERE f.episode = e.id), player, outcome, score,"
                " world_file, world_hash FROM episodes e ORDER BY id");
    if (!s.ok()) return Fail("listing the episodes");
    std::vector<EpisodeInfo> out;
    auto text = [&](int c) {
      const unsigned char* v = sqlite3_column_text(s.get(), c);
      return v ? std::string(reinterpret_cast<const char*>(v)) : std::string();
    };
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      auto i = codec::UnpackInfo(
          text,
          [&](int c) {
            // A NULL number (a damaged row) reads as NaN, which UnpackInfo refuses, not as 0.
            return sqlite3_column_type(s.get(), c) == SQLITE_NULL && c < 17 && c != 8 && c != 10
                       ? std::numeric_limits<double>::quiet_NaN()
                       : sqlite3_column_double(s.get(), c);
          },
          file_);
      if (!i.ok()) return i.error();
      out.push_back(std::move(i).value());
    }
    if (rc != SQLITE_DONE) return Fail("reading the episodes");
    return out;
  }

  Result<std::vector<Frame>> DoFrames(std::int64_t episode, std::int64_t first, std::int64_t last,
                                      std::int64_t limit) override {
    Statement s(db_, "SELECT tick, t, input, base, q, objects, furniture_q, arms FROM frames WHERE episode = ? AND"
                     " tick BETWEEN ? AND ? ORDER BY tick LIMIT ?");
    sqlite3_bind_int64(s.get(), 1, episode);
    sqlite3_bind_int64(s.get(), 2, first);
    sqlite3_bind_int64(s.get(), 3, last);
    sqlite3_bind_int64(s.get(), 4, limit);
    std::vector<Frame> out;
    int rc;
    auto column = [&](int c) {
      return codec::BlobView{sqlite3_column_blob(s.get(), c), static_cast<size_t>(std::max(0, sqlite3_column_bytes(s.get(), c)))};
    };
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      Frame f;
      f.tick = sqlite3_column_int64(s.get(), 0);
      f.t = sqlite3_column_double(s.get(), 1);
      if (Status b = codec::UnpackFrame([&](int k) { return column(2 + k); }, f, file_ + ": episode " + std::to_string(episode));
          !b.ok()) {
        return b.error();
      }
      out.push_back(std::move(f));
    }
    if (rc != SQLITE_DONE) return Fail("reading frames");
    return out;
  }

  Result<std::vector<EventRecord>> DoEvents(std::int64_t episode) override {
    Statement s(db_, "SELECT t, kind, subject, other, value, json FROM events WHERE episode = ? ORDER BY seq");
    sqlite3_bind_int64(s.get(), 1, episode);
    std::vector<EventRecord> out;
    auto text = [&](int c) {
      const unsigned char* v = sqlite3_column_text(s.get(), c);
      return v ? std::string(reinterpret_cast<const char*>(v)) : std::string();
    };
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      out.push_back({sqlite3_column_double(s.get(), 0), text(1), text(2), text(3), sqlite3_column_double(s.get(), 4), text(5)});
    }
    if (rc != SQLITE_DONE) return Fail("reading events");
    return out;
  }

  Status DoDelete(std::int64_t episode) override {
    Statement s(db_, "DELETE FROM episodes WHERE id = ?");
    sqlite3_bind_int64(s.get(), 1, episode);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Fail("deleting the episode");
    if (sqlite3_changes(db_) == 0) return NotFound(file_ + ": no episode " + std::to_string(episode));
    return {};
  }

  sqlite3* db_ = nullptr;
  std::string file_;
  std::map<std::int64_t, std::int64_t> next_seq_;
};

}  // namespace

Result<std::unique_ptr<EpisodeStore>> OpenSqliteStore(const std::filesystem::path& path) { return SqliteStore::Open(path); }

}  // namespace deimos::record
