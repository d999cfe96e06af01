#include "deimos/record/store.h"

#include "deimos/record/codec.h"

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <map>
#include <optional>
#include <set>

namespace deimos::record {

namespace {

using nlohmann::json;
constexpr int kApplicationId = 0x44454D53;  // "DEMS"
using codec::kSchemaVersion;

std::vector<double> Blob(const void* data, int bytes) {
  std::vector<double> v(static_cast<size_t>(std::max(0, bytes)) / sizeof(double));
  if (!v.empty()) std::memcpy(v.data(), data, v.size() * sizeof(double));
  return v;
}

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
          "PRAGMA application_id=1145392467; PRAGMA user_version=1;"
          "CREATE TABLE episodes(id INTEGER PRIMARY KEY, robot TEXT NOT NULL, profile TEXT, world TEXT NOT NULL, task TEXT,"
          " software TEXT, rate REAL, started REAL, ended REAL, complete INTEGER NOT NULL DEFAULT 0, calibration TEXT,"
          " dofs TEXT, links TEXT, objects TEXT, furniture_dofs TEXT, arms TEXT, robot_urdf TEXT);"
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
                " dofs, links, objects, furniture_dofs, arms, robot_urdf) VALUES(?,?,?,?,?,?,?,0,0,?,?,?,?,?,?,?)");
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

  Status DoEnd(std::int64_t episode, double ended) override {
    Statement s(db_, "UPDATE episodes SET ended = ?, complete = 1 WHERE id = ?");
    sqlite3_bind_double(s.get(), 1, ended);
    sqlite3_bind_int64(s.get(), 2, episode);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Fail("ending the episode");
    if (sqlite3_changes(db_) == 0) return NotFound(file_ + ": no episode " + std::to_string(episode));
    return {};
  }

  Result<std::vector<EpisodeInfo>> DoList() override {
    Statement s(db_,
                "SELECT id, robot, profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,"
                " objects, furniture_dofs, arms, robot_urdf,"
                " (SELECT count(*) FROM frames f WHERE f.episode = e.id), (SELECT count(*) FROM events v WHERE v.episode = e.id),"
                " (SELECT max(t) FROM frames f WHERE f.episode = e.id)"
                " FROM episodes e ORDER BY id");
    if (!s.ok()) return Fail("listing the episodes");
    std::vector<EpisodeInfo> out;
    auto text = [&](int c) {
      const unsigned char* v = sqlite3_column_text(s.get(), c);
      return v ? std::string(reinterpret_cast<const char*>(v)) : std::string();
    };
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      EpisodeInfo i = codec::UnpackInfo(text, [&](int c) { return sqlite3_column_double(s.get(), c); });
      out.push_back(std::move(i));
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
    auto column = [&](int c) { return Blob(sqlite3_column_blob(s.get(), c), sqlite3_column_bytes(s.get(), c)); };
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

// --- The checks every back end gets. ---------------------------------------------------------

Result<std::int64_t> EpisodeStore::BeginEpisode(const EpisodeInfo& info) {
  if (info.robot.empty() || info.world.empty()) return InvalidInput("episode: the robot and the world need names");
  for (const auto* names : {&info.dofs, &info.objects, &info.links}) {
    if (std::set<std::string>(names->begin(), names->end()).size() != names->size()) {
      return InvalidInput("episode: a name is given twice");
    }
  }
  auto id = DoBegin(info);
  if (id.ok()) shapes_.push_back({*id, {info.dofs.size(), info.objects.size(), info.furniture_dofs.size(), info.arms.size()}});
  return id;
}

Status EpisodeStore::Append(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) {
  auto shape = std::find_if(shapes_.begin(), shapes_.end(), [&](const auto& s) { return s.first == episode; });
  if (shape == shapes_.end()) return InvalidInput("episode " + std::to_string(episode) + ": not being recorded here");
  for (const Frame& f : frames) {
    const Shape& s = shape->second;
    if (f.q.size() != s.q || f.objects.size() != s.objects || f.furniture_q.size() != s.furniture || f.arms.size() != s.arms) {
      return InvalidInput("episode " + std::to_string(episode) + ", tick " + std::to_string(f.tick) +
                          ": the frame does not match the episode's DOFs, objects or arms");
    }
    for (double v : f.q) {
      if (!std::isfinite(v)) return InvalidInput("episode " + std::to_string(episode) + ", tick " + std::to_string(f.tick) + ": q is not finite");
    }
  }
  return DoAppend(episode, frames, events);
}

Status EpisodeStore::EndEpisode(std::int64_t episode, double ended) { return DoEnd(episode, ended); }

Status EpisodeStore::Resume(std::int64_t episode) {
  auto info = Get(episode);
  if (!info.ok()) return info.error();
  if (std::none_of(shapes_.begin(), shapes_.end(), [&](const auto& s) { return s.first == episode; })) {
    shapes_.push_back({episode, {info->dofs.size(), info->objects.size(), info->furniture_dofs.size(), info->arms.size()}});
  }
  return {};
}
Result<std::vector<EpisodeInfo>> EpisodeStore::List() { return DoList(); }

Result<EpisodeInfo> EpisodeStore::Get(std::int64_t episode) {
  auto all = DoList();
  if (!all.ok()) return all.error();
  for (EpisodeInfo& i : *all) {
    if (i.id == episode) return std::move(i);
  }
  return NotFound(Where() + ": no episode " + std::to_string(episode));
}

Result<std::vector<Frame>> EpisodeStore::Frames(std::int64_t episode, std::int64_t first, std::int64_t last,
                                                 std::int64_t limit) {
  if (limit <= 0) return InvalidInput("frames: the limit must be positive");
  return DoFrames(episode, first, last, limit);
}

Status ForEachFrame(EpisodeStore& store, std::int64_t episode, const std::function<Status(const Frame&)>& f,
                    const std::function<void(std::int64_t)>& progress) {
  constexpr std::int64_t kChunk = 1000;
  std::int64_t done = 0;
  for (std::int64_t next = INT64_MIN;;) {  // keyset paging: after the last tick read
    auto frames = store.Frames(episode, next, INT64_MAX, kChunk);
    if (!frames.ok()) return frames.error();
    if (frames->empty()) return {};
    for (const Frame& fr : *frames) {
      if (Status s = f(fr); !s.ok()) return s;
    }
    done += static_cast<std::int64_t>(frames->size());
    if (progress) progress(done);
    if (frames->back().tick == INT64_MAX) return {};
    next = frames->back().tick + 1;
  }
}
Result<std::vector<EventRecord>> EpisodeStore::Events(std::int64_t episode) { return DoEvents(episode); }
Status EpisodeStore::Delete(std::int64_t episode) { return DoDelete(episode); }

Result<std::unique_ptr<EpisodeStore>> OpenSqliteStore(const std::filesystem::path& path) { return SqliteStore::Open(path); }

Result<std::int64_t> AppendEpisode(EpisodeStore& from, std::int64_t from_episode, EpisodeStore& to, std::int64_t to_episode,
                                   const std::function<void(std::int64_t)>& progress) {
  auto events = from.Events(from_episode);
  if (!events.ok()) return events.error();
  std::vector<Frame> batch;
  std::int64_t copied = 0;
  bool events_sent = false;
  auto flush = [&]() -> Status {
    const std::vector<EventRecord> none;
    if (Status s = to.Append(to_episode, batch, events_sent ? none : *events); !s.ok()) return s;
    events_sent = true;
    copied += static_cast<std::int64_t>(batch.size());
    batch.clear();
    if (progress) progress(copied);
    return {};
  };
  Status s = ForEachFrame(from, from_episode, [&](const Frame& f) -> Status {
    batch.push_back(f);
    return batch.size() == 1000 ? flush() : Status{};
  });
  if (s.ok() && (!batch.empty() || !events_sent)) s = flush();
  if (!s.ok()) return s.error();
  return copied;
}

bool IsDatabaseUrl(const std::string& where) {
  return where.rfind("postgresql://", 0) == 0 || where.rfind("postgres://", 0) == 0;
}

Result<std::unique_ptr<EpisodeStore>> OpenStore(const std::string& where) {
  if (IsDatabaseUrl(where)) return OpenPostgresStore(where);
  return OpenSqliteStore(where);
}

}  // namespace deimos::record
