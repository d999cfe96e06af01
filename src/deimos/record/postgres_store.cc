// The PostgreSQL episode store: the SQLite schema in PostgreSQL types (docs/recording.md),
// frames by binary COPY, a lost connection re-established and resynchronised on the next call.
#include <libpq-fe.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "deimos/record/codec.h"
#include "deimos/record/store.h"

namespace deimos::record {

namespace {

static_assert(std::endian::native == std::endian::little, "the blobs are little-endian doubles");

struct ResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};
using PgResult = std::unique_ptr<PGresult, ResultDeleter>;

}  // namespace

std::string Redacted(const std::string& url) {
  std::string out = url;
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t at = out.find('@', scheme + 3);
    const size_t colon = out.find(':', scheme + 3);
    if (at != std::string::npos && colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
  }
  const size_t pw = out.find("password=");
  if (pw != std::string::npos) {
    const size_t end = out.find_first_of(" &", pw);
    out.replace(pw + 9, (end == std::string::npos ? out.size() : end) - pw - 9, "***");
  }
  return out;
}

namespace {

// --- Binary COPY: network byte order. ------------------------------------------------------------
void PutInt16(std::string& b, std::int16_t v) {
  const auto u = static_cast<std::uint16_t>(v);
  b.push_back(static_cast<char>(u >> 8));
  b.push_back(static_cast<char>(u & 0xff));
}
void PutInt32(std::string& b, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<char>((u >> s) & 0xff));
}
void PutInt64(std::string& b, std::int64_t v) {
  const auto u = static_cast<std::uint64_t>(v);
  for (int s = 56; s >= 0; s -= 8) b.push_back(static_cast<char>((u >> s) & 0xff));
}
void PutField(std::string& b, std::int64_t v) {
  PutInt32(b, 8);
  PutInt64(b, v);
}
void PutField(std::string& b, double v) {
  PutInt32(b, 8);
  PutInt64(b, std::bit_cast<std::int64_t>(v));
}
void PutField(std::string& b, const std::vector<double>& v) {
  PutInt32(b, static_cast<std::int32_t>(v.size() * sizeof(double)));
  b.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
}

std::int64_t GetInt64(const char* p) {
  std::uint64_t u = 0;
  for (int k = 0; k < 8; ++k) u = (u << 8) | static_cast<unsigned char>(p[k]);
  return static_cast<std::int64_t>(u);
}
double GetDouble(const char* p) { return std::bit_cast<double>(GetInt64(p)); }

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

constexpr const char* kSchema =
    "CREATE TABLE deimos_store(application TEXT NOT NULL, schema_version INTEGER NOT NULL);"
    "INSERT INTO deimos_store VALUES('deimos episodes', 3);"
    "CREATE TABLE episodes(id BIGSERIAL PRIMARY KEY, robot TEXT NOT NULL, profile TEXT, world TEXT NOT NULL, task TEXT,"
    " software TEXT, rate DOUBLE PRECISION, started DOUBLE PRECISION, ended DOUBLE PRECISION,"
    " complete BOOLEAN NOT NULL DEFAULT false, calibration TEXT, dofs TEXT, links TEXT, objects TEXT,"
    " furniture_dofs TEXT, arms TEXT, robot_urdf TEXT, player TEXT, outcome TEXT, score TEXT, world_file TEXT,"
    " world_hash TEXT);"
    "CREATE INDEX episodes_by_task ON episodes(task, outcome);"
    "CREATE TABLE frames(episode BIGINT NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, tick BIGINT NOT NULL,"
    " t DOUBLE PRECISION NOT NULL, input BYTEA, base BYTEA, q BYTEA, objects BYTEA, furniture_q BYTEA, arms BYTEA,"
    " PRIMARY KEY(episode, tick));"
    "CREATE INDEX frames_by_time ON frames(episode, t);"
    "CREATE TABLE events(episode BIGINT NOT NULL REFERENCES episodes(id) ON DELETE CASCADE, seq BIGINT NOT NULL,"
    " t DOUBLE PRECISION NOT NULL, kind TEXT NOT NULL, subject TEXT, other TEXT, value DOUBLE PRECISION, json TEXT,"
    " PRIMARY KEY(episode, seq));"
    "CREATE INDEX events_by_time ON events(episode, t);"
    "CREATE INDEX events_by_subject ON events(episode, subject, t);"
    "CREATE INDEX events_by_kind ON events(episode, kind, t);";

class PostgresStore : public EpisodeStore {
 public:
  ~PostgresStore() override {
    if (conn_) PQfinish(conn_);
  }

  static Result<std::unique_ptr<EpisodeStore>> Open(const std::string& url) {
    auto store = std::unique_ptr<PostgresStore>(new PostgresStore());
    store->where_ = Redacted(url);
    // connect_timeout first: a value in the URL overrides it.
    const char* keys[] = {"connect_timeout", "fallback_application_name", "dbname", nullptr};
    const char* values[] = {"5", "deimos", url.c_str(), nullptr};
    store->conn_ = PQconnectdbParams(keys, values, 1);
    if (!store->conn_ || PQstatus(store->conn_) != CONNECTION_OK) {
      return Error{ErrorCode::kUnavailable, store->where_ + ": cannot connect: " + store->ConnectionMessage()};
    }
    PQsetNoticeProcessor(store->conn_, [](void*, const char*) {}, nullptr);
    if (Status s = store->EnsureSchema(); !s.ok()) return s.error();
    return std::unique_ptr<EpisodeStore>(std::move(store));
  }

  std::string Where() const override { return where_; }

  std::int64_t Bytes(std::int64_t episode) override {
    auto r = Query(
        "SELECT (SELECT coalesce(sum(octet_length(input) + octet_length(base) + octet_length(q) + octet_length(objects) +"
        " octet_length(furniture_q) + octet_length(arms) + 24), 0) FROM frames WHERE episode = $1) +"
        " (SELECT coalesce(sum(octet_length(json) + 40), 0) FROM events WHERE episode = $1)",
        {std::to_string(episode)});
    return r.ok() && PQntuples(r->get()) == 1 ? std::stoll(PQgetvalue(r->get(), 0, 0)) : 0;
  }

 private:
  PostgresStore() = default;

  std::string ConnectionMessage() const {
    std::string m = conn_ ? PQerrorMessage(conn_) : "out of memory";
    while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
    for (char& c : m) {
      if (c == '\n') c = ' ';
    }
    return m;
  }

  // An error of the last call: kUnavailable when the connection is gone (the caller may retry).
  Error Fail(const std::string& what, const PGresult* r = nullptr) {
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      broken_ = true;
      return Error{ErrorCode::kUnavailable, where_ + ": " + what + ": the database cannot be reached (" +
                                                ConnectionMessage() + ")"};
    }
    std::string m = r ? PQresultErrorMessage(r) : PQerrorMessage(conn_);
    while (!m.empty() && m.back() == '\n') m.pop_back();
    return Error{ErrorCode::kIo, where_ + ": " + what + ": " + m};
  }

  // Reconnects after a lost connection.
  Status Connect() {
    if (!broken_ && PQstatus(conn_) == CONNECTION_OK) return {};
    PQreset(conn_);
    if (PQstatus(conn_) != CONNECTION_OK) {
      return Error{ErrorCode::kUnavailable, where_ + ": the database cannot be reached (" + ConnectionMessage() + ")"};
    }
    broken_ = false;
    resync_ = true;
    return {};
  }

  Result<PgResult> Query(const char* sql, const std::vector<std::string>& params = {}, int result_format = 0) {
    if (Status c = Connect(); !c.ok()) return c.error();
    std::vector<const char*> values;
    for (const std::string& p : params) values.push_back(p.c_str());
    PgResult r(PQexecParams(conn_, sql, static_cast<int>(values.size()), nullptr, values.data(), nullptr, nullptr,
                            result_format));
    const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
    if (st != PGRES_TUPLES_OK && st != PGRES_COMMAND_OK) return Fail("query failed", r.get());
    return r;
  }

  Status Exec(const char* sql) {
    PgResult r(PQexec(conn_, sql));
    const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
    if (st != PGRES_TUPLES_OK && st != PGRES_COMMAND_OK) return Fail(sql, r.get());
    return {};
  }

  void Rollback() {
    if (PQstatus(conn_) == CONNECTION_OK && PQtransactionStatus(conn_) != PQTRANS_IDLE) PQclear(PQexec(conn_, "ROLLBACK"));
  }

  Status EnsureSchema() {
    auto ours = Query("SELECT to_regclass('deimos_store') IS NOT NULL");
    if (!ours.ok()) return ours.error();
    if (std::string(PQgetvalue(ours->get(), 0, 0)) != "t") {
      // Create it, unless another station is doing so right now, or the database holds something else.
      if (Status s = Exec("BEGIN"); !s.ok()) return s;
      if (Status s = Exec("SELECT pg_advisory_xact_lock(1145392467)"); !s.ok()) return Rollback(), s;
      auto again = Query("SELECT to_regclass('deimos_store') IS NOT NULL,"
                         " (SELECT count(*) FROM information_schema.tables WHERE table_schema = current_schema())");
      if (!again.ok()) return Rollback(), again.error();
      const bool created = std::string(PQgetvalue(again->get(), 0, 0)) == "t";
      const long tables = std::stol(PQgetvalue(again->get(), 0, 1));
      if (!created && tables > 0) {
        Rollback();
        return InvalidInput(where_ + ": a PostgreSQL database, but not a Deimos episode store (it has " +
                            std::to_string(tables) + " tables of something else)");
      }
      if (!created) {
        if (Status s = Exec(kSchema); !s.ok()) return Rollback(), s;
      }
      if (Status s = Exec("COMMIT"); !s.ok()) return s;
    }
    auto version = Query("SELECT application, schema_version FROM deimos_store");
    if (!version.ok()) return version.error();
    if (PQntuples(version->get()) != 1 || std::string(PQgetvalue(version->get(), 0, 0)) != "deimos episodes") {
      return InvalidInput(where_ + ": its deimos_store table is not one Deimos wrote");
    }
    const int v = std::stoi(PQgetvalue(version->get(), 0, 1));
    if (v > codec::kSchemaVersion) {
      return InvalidInput(where_ + ": written by a newer Deimos (schema " + std::to_string(v) + "; this one reads up to " +
                          std::to_string(codec::kSchemaVersion) + ")");
    }
    // Older schemas gain their columns once, whoever comes first: schema 1 (before rooms) the
    // task game's, schema 2 which world an episode was recorded in.
    if (v < 3) {
      if (Status s = Exec("BEGIN"); !s.ok()) return s;
      if (Status s = Exec("SELECT pg_advisory_xact_lock(1145392467)"); !s.ok()) return Rollback(), s;
      if (Status s = Exec("ALTER TABLE episodes ADD COLUMN IF NOT EXISTS player TEXT, ADD COLUMN IF NOT EXISTS outcome TEXT,"
                          " ADD COLUMN IF NOT EXISTS score TEXT, ADD COLUMN IF NOT EXISTS world_file TEXT,"
                          " ADD COLUMN IF NOT EXISTS world_hash TEXT;"
                          "CREATE INDEX IF NOT EXISTS episodes_by_task ON episodes(task, outcome);"
                          "UPDATE deimos_store SET schema_version = 3;");
          !s.ok()) {
        return Rollback(), s;
      }
      if (Status s = Exec("COMMIT"); !s.ok()) return s;
    }
    return {};
  }

  Result<std::int64_t> DoBegin(const EpisodeInfo& info) override {
    auto r = Query(
        "INSERT INTO episodes(robot, profile, world, task, software, rate, started, ended, complete, calibration, dofs,"
        " links, objects, furniture_dofs, arms, robot_urdf, player, world_file, world_hash)"
        " VALUES($1,$2,$3,$4,$5,$6,$7,0,false,$8,$9,$10,$11,$12,$13,$14,$15,$16,$17) RETURNING id",
        {info.robot, info.profile, info.world, info.task, info.software, Number(info.rate), Number(info.started),
         info.calibration, codec::NamesJson(info.dofs), codec::NamesJson(info.links), codec::NamesJson(info.objects),
         codec::NamesJson(info.furniture_dofs), codec::NamesJson(info.arms), info.robot_urdf, info.player,
         info.world_file, info.world_hash});
    if (!r.ok()) return r.error();
    const std::int64_t id = std::stoll(PQgetvalue(r->get(), 0, 0));
    next_seq_[id] = 0;
    return id;
  }

  // After a reconnect: what of the episode reached the database before the connection broke.
  Status Resync(std::int64_t episode) {
    auto r = Query("SELECT coalesce((SELECT max(tick) FROM frames WHERE episode = $1), -9223372036854775807),"
                   " coalesce((SELECT max(seq) + 1 FROM events WHERE episode = $1), 0)",
                   {std::to_string(episode)});
    if (!r.ok()) return r.error();
    committed_tick_[episode] = std::stoll(PQgetvalue(r->get(), 0, 0));
    db_next_seq_[episode] = std::stoll(PQgetvalue(r->get(), 0, 1));
    return {};
  }

  Status DoAppend(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) override {
    if (Status c = Connect(); !c.ok()) return c;
    if (resync_) {
      for (auto& [id, seq] : next_seq_) {
        if (Status s = Resync(id); !s.ok()) return s;
      }
      resync_ = false;
    }
    if (!next_seq_.count(episode)) {  // an episode begun elsewhere (Resume): go on after its events
      auto r = Query("SELECT coalesce(max(seq) + 1, 0) FROM events WHERE episode = $1", {std::to_string(episode)});
      if (!r.ok()) return r.error();
      next_seq_[episode] = std::stoll(PQgetvalue(r->get(), 0, 0));
    }
    // Frames and events that a commit delivered just before the connection broke are skipped:
    // ticks only grow within an episode, and events are re-sent in their order.
    std::int64_t& seq = next_seq_[episode];
    size_t skip_events = 0;
    std::int64_t floor = INT64_MIN;
    if (auto c = committed_tick_.find(episode); c != committed_tick_.end()) {
      floor = c->second;
      const std::int64_t db_seq = db_next_seq_[episode];
      if (db_seq > seq) {
        skip_events = static_cast<size_t>(db_seq - seq);
        seq = db_seq;
      }
    }
    if (Status s = Exec("BEGIN"); !s.ok()) return s;
    size_t copied = 0;
    std::string buffer("PGCOPY\n\377\r\n\0", 11);
    PutInt32(buffer, 0);
    PutInt32(buffer, 0);
    std::vector<double> base(7);
    for (const Frame& f : frames) {
      if (f.tick <= floor) continue;
      ++copied;
      PutInt16(buffer, 9);
      PutField(buffer, episode);
      PutField(buffer, f.tick);
      PutField(buffer, f.t);
      PutField(buffer, f.input);
      base.assign(f.base.begin(), f.base.end());
      PutField(buffer, base);
      PutField(buffer, f.q);
      PutField(buffer, codec::PackPoses(f.objects));
      PutField(buffer, f.furniture_q);
      PutField(buffer, codec::PackArms(f.arms));
    }
    PutInt16(buffer, -1);
    if (copied > 0) {
      PgResult start(PQexec(conn_, "COPY frames FROM STDIN (FORMAT binary)"));
      if (!start || PQresultStatus(start.get()) != PGRES_COPY_IN) {
        Error e = Fail("writing frames", start.get());
        return Rollback(), e;
      }
      if (PQputCopyData(conn_, buffer.data(), static_cast<int>(buffer.size())) != 1 || PQputCopyEnd(conn_, nullptr) != 1) {
        Error e = Fail("writing frames");
        return Rollback(), e;
      }
      for (PgResult r(PQgetResult(conn_)); r; r.reset(PQgetResult(conn_))) {
        if (PQresultStatus(r.get()) != PGRES_COMMAND_OK) {
          Error e = Fail("writing frames", r.get());
          while (PGresult* rest = PQgetResult(conn_)) PQclear(rest);
          return Rollback(), e;
        }
      }
    }
    std::int64_t next = seq;
    for (size_t k = skip_events; k < events.size(); ++k) {
      const EventRecord& ev = events[k];
      auto r = Query("INSERT INTO events VALUES($1,$2,$3,$4,$5,$6,$7,$8)",
                     {std::to_string(episode), std::to_string(next++), Number(ev.t), ev.kind, ev.subject, ev.other,
                      Number(ev.value), ev.json});
      if (!r.ok()) return Rollback(), r.error();
    }
    if (Status s = Exec("COMMIT"); !s.ok()) return s;
    seq = next;
    committed_tick_.erase(episode);
    return {};
  }

  Status DoEnd(std::int64_t episode, double ended, const std::string& outcome, const std::string& score) override {
    auto r = Query("UPDATE episodes SET ended = $1, complete = true, outcome = NULLIF($3, ''), score = NULLIF($4, '') WHERE id = $2",
                   {Number(ended), std::to_string(episode), outcome, score});
    if (!r.ok()) return r.error();
    if (std::string(PQcmdTuples(r->get())) == "0") return NotFound(where_ + ": no episode " + std::to_string(episode));
    return {};
  }

  Result<std::vector<EpisodeInfo>> DoList() override {
    auto r = Query(
        "SELECT id, robot, profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,"
        " objects, furniture_dofs, arms, robot_urdf,"
        " (SELECT count(*) FROM frames f WHERE f.episode = e.id), (SELECT count(*) FROM events v WHERE v.episode = e.id),"
        " coalesce((SELECT max(t) FROM frames f WHERE f.episode = e.id), 0), player, outcome, score,"
        " world_file, world_hash FROM episodes e ORDER BY id");
    if (!r.ok()) return r.error();
    std::vector<EpisodeInfo> out;
    PGresult* res = r->get();
    for (int row = 0; row < PQntuples(res); ++row) {
      auto text = [&](int c) { return std::string(PQgetvalue(res, row, c)); };
      auto i = codec::UnpackInfo(
          text,
          [&](int c) {
            const std::string v = text(c);
            if (v == "t") return 1.0;
            if (v == "f" || v.empty()) return 0.0;
            char* end = nullptr;
            const double d = std::strtod(v.c_str(), &end);
            return end && *end == 0 ? d : std::numeric_limits<double>::quiet_NaN();
          },
          where_);
      if (!i.ok()) return i.error();
      out.push_back(std::move(i).value());
    }
    return out;
  }

  Result<std::vector<Frame>> DoFrames(std::int64_t episode, std::int64_t first, std::int64_t last,
                                      std::int64_t limit) override {
    auto r = Query("SELECT tick, t, input, base, q, objects, furniture_q, arms FROM frames WHERE episode = $1 AND"
                   " tick BETWEEN $2 AND $3 ORDER BY tick LIMIT $4",
                   {std::to_string(episode), std::to_string(first), std::to_string(last), std::to_string(limit)}, 1);
    if (!r.ok()) return r.error();
    PGresult* res = r->get();
    std::vector<Frame> out;
    out.reserve(static_cast<size_t>(PQntuples(res)));
    for (int row = 0; row < PQntuples(res); ++row) {
      auto blob = [&](int c) {
        return codec::BlobView{PQgetvalue(res, row, c), static_cast<size_t>(std::max(0, PQgetlength(res, row, c)))};
      };
      Frame f;
      f.tick = GetInt64(PQgetvalue(res, row, 0));
      f.t = GetDouble(PQgetvalue(res, row, 1));
      if (Status b = codec::UnpackFrame([&](int k) { return blob(2 + k); }, f, where_ + ": episode " + std::to_string(episode));
          !b.ok()) {
        return b.error();
      }
      out.push_back(std::move(f));
    }
    return out;
  }

  Result<std::vector<EventRecord>> DoEvents(std::int64_t episode) override {
    auto r = Query("SELECT t, kind, subject, other, value, json FROM events WHERE episode = $1 ORDER BY seq",
                   {std::to_string(episode)});
    if (!r.ok()) return r.error();
    PGresult* res = r->get();
    std::vector<EventRecord> out;
    for (int row = 0; row < PQntuples(res); ++row) {
      out.push_back({std::stod(PQgetvalue(res, row, 0)), PQgetvalue(res, row, 1), PQgetvalue(res, row, 2),
                     PQgetvalue(res, row, 3), std::stod(PQgetvalue(res, row, 4)), PQgetvalue(res, row, 5)});
    }
    return out;
  }

  Status DoDelete(std::int64_t episode) override {
    auto r = Query("DELETE FROM episodes WHERE id = $1", {std::to_string(episode)});
    if (!r.ok()) return r.error();
    if (std::string(PQcmdTuples(r->get())) == "0") return NotFound(where_ + ": no episode " + std::to_string(episode));
    return {};
  }

  PGconn* conn_ = nullptr;
  std::string where_;
  bool broken_ = false, resync_ = false;
  std::map<std::int64_t, std::int64_t> next_seq_;       // episodes written through this connection
  std::map<std::int64_t, std::int64_t> committed_tick_;  // after a resync: the last tick the database has
  std::map<std::int64_t, std::int64_t> db_next_seq_;     // after a resync: the next event number it expects
};

}  // namespace

Result<std::unique_ptr<EpisodeStore>> OpenPostgresStore(const std::string& url) { return PostgresStore::Open(url); }

}  // namespace deimos::record
