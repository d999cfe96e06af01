#pragma once
/// @file
/// The episode store: where episodes go (SQLite by default; docs/recording.md has the schema),
/// and the recorder that writes to it off the tick thread.

#include <array>
#include <condition_variable>
#include <optional>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <memory>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/episode.h"

namespace deimos::record {

/// Non-virtual interface: each public call validates, then calls the back end's Do...(), so
/// every back end gets the same checks. Not thread-safe: one thread at a time.
class EpisodeStore {
 public:
  virtual ~EpisodeStore() = default;

  /// Starts an episode; returns its id. Errors: empty robot/world names, duplicate DOF names.
  Result<std::int64_t> BeginEpisode(const EpisodeInfo& info);
  /// Appends frames (each with as many q, objects, arms as the episode's names) and events.
  Status Append(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events);
  /// Marks the episode complete at `ended` (s since the epoch).
  Status EndEpisode(std::int64_t episode, double ended);
  /// Lets Append() go on with an episode begun elsewhere (a cut-off one, to add what was
  /// spilled): frames must come after its last tick. Errors: no such episode.
  Status Resume(std::int64_t episode);

  Result<std::vector<EpisodeInfo>> List();
  Result<EpisodeInfo> Get(std::int64_t episode);
  /// Frames with first_tick <= tick <= last_tick, in tick order, at most `limit` of them.
  Result<std::vector<Frame>> Frames(std::int64_t episode, std::int64_t first_tick = 0,
                                    std::int64_t last_tick = INT64_MAX, std::int64_t limit = INT64_MAX);
  /// Events in the order they happened.
  Result<std::vector<EventRecord>> Events(std::int64_t episode);
  Status Delete(std::int64_t episode);
  /// Bytes the store takes for this episode (approximate for SQLite: its share of pages).
  virtual std::int64_t Bytes(std::int64_t episode) = 0;
  /// The file or database, for messages (a URL without its password).
  virtual std::string Where() const = 0;

 private:
  virtual Result<std::int64_t> DoBegin(const EpisodeInfo& info) = 0;
  virtual Status DoAppend(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) = 0;
  virtual Status DoEnd(std::int64_t episode, double ended) = 0;
  virtual Result<std::vector<EpisodeInfo>> DoList() = 0;
  virtual Result<std::vector<Frame>> DoFrames(std::int64_t episode, std::int64_t first, std::int64_t last,
                                              std::int64_t limit) = 0;
  virtual Result<std::vector<EventRecord>> DoEvents(std::int64_t episode) = 0;
  virtual Status DoDelete(std::int64_t episode) = 0;
  // Sizes per episode, kept to check Append.
  struct Shape {
    size_t q, objects, furniture, arms;
  };
  std::vector<std::pair<std::int64_t, Shape>> shapes_;
};

/// Calls `f` with every frame of an episode in tick order, reading a chunk at a time (episodes
/// can be long; ticks need not start at 0, a server's count from its start), and
/// `progress(frames done)` after each chunk. Stops at the first error `f` returns.
Status ForEachFrame(EpisodeStore& store, std::int64_t episode, const std::function<Status(const Frame&)>& f,
                    const std::function<void(std::int64_t)>& progress = {});

/// Appends the frames and events of `from_episode` in `from` to `to_episode` in `to` (begun or
/// resumed there), a thousand frames per commit; returns how many frames it copied.
/// `progress(frames done)` after each commit.
Result<std::int64_t> AppendEpisode(EpisodeStore& from, std::int64_t from_episode, EpisodeStore& to, std::int64_t to_episode,
                                   const std::function<void(std::int64_t)>& progress = {});

/// Opens (or creates) a SQLite episode file: WAL journal, synchronous=NORMAL (a crash of the
/// process loses nothing committed; a power cut may lose the last commits). Errors: the file is
/// not SQLite, or is SQLite but not a Deimos store, or is of a newer schema.
Result<std::unique_ptr<EpisodeStore>> OpenSqliteStore(const std::filesystem::path& path);

/// Connects to a PostgreSQL database (`postgresql://user@host:port/db?...`, any libpq URL or
/// conninfo), creating the schema in an empty database. Many stations may record into one
/// database at once. Errors: unreachable (kUnavailable), not a Deimos store, a newer schema.
/// A connection lost later is re-established on the next call; a call that fails because the
/// server is away returns kUnavailable and may be repeated with the same frames: frames and
/// events that reached the database before the connection broke are not written twice.
Result<std::unique_ptr<EpisodeStore>> OpenPostgresStore(const std::string& url);

/// `postgresql://...` or `postgres://...` opens PostgreSQL; anything else is a SQLite file.
Result<std::unique_ptr<EpisodeStore>> OpenStore(const std::string& where);
bool IsDatabaseUrl(const std::string& where);
/// A database URL or conninfo without its password (for messages); a file path as it is.
std::string Redacted(const std::string& where);

struct RecorderOptions {
  double flush_seconds = 0.25;  ///< how often the writer commits
  /// While the database cannot be reached, frames wait in memory up to this much episode time;
  /// beyond it, the episode goes on in a local SQLite file (`spill`), with a warning.
  double max_buffer_seconds = 120;
  /// Where to spill; empty: deimos-spill-<episode>-<time>.db in the current directory.
  std::filesystem::path spill;
  /// Told about outages, their end and spills (from the writer thread). Default: standard error.
  std::function<void(const std::string&)> warn;
};

/// What the recorder is doing, for the HUD and the API.
struct RecorderStatus {
  enum class State { kRecording, kBuffering, kSpilled } state = State::kRecording;
  std::int64_t episode = 0;   ///< in the store (or in the spill file once spilled); 0 until open
  std::int64_t written = 0;   ///< frames committed (to the database or the spill file)
  std::int64_t buffered = 0;  ///< frames waiting in memory
  std::string message;        ///< the last warning, if any
};

/// Records one episode from the tick thread: Add() only moves the frame into a buffer; a writer
/// thread commits what has come every `flush_seconds`, so a killed process loses at most that
/// much (plus the frame being written).
class Recorder {
 public:
  static Result<std::unique_ptr<Recorder>> Start(std::unique_ptr<EpisodeStore> store, const EpisodeInfo& info,
                                                 RecorderOptions options = {});
  /// Opens `where` (OpenStore) on the writer thread, so that the caller (the tick thread) never
  /// waits for a connection. Frames wait while the database cannot be reached, as after an
  /// outage; a store that refuses the episode (not a Deimos store, say) spills at once.
  static std::unique_ptr<Recorder> Open(const std::string& where, const EpisodeInfo& info, RecorderOptions options = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// From the tick thread. Never blocks on the database.
  void Add(Frame frame, std::vector<EventRecord> events);
  /// Writes what is left and marks the episode complete. If it spilled and the database is back
  /// by then, the spilled part is added to the database's episode (which is then complete) and
  /// the spill file removed; otherwise the spill file keeps it (and says so). Returns the first
  /// error that lost frames, if any.
  Status Finish(double ended);
  /// The episode's id in the store (0 until the store is open).
  std::int64_t episode() const;
  std::int64_t frames_written() const;
  RecorderStatus status() const;

 private:
  Recorder() = default;
  void Run();
  /// Writer thread: tries to write `unsent_`; true when it is empty afterwards.
  bool Flush(bool last);
  void Spill(const std::string& why);
  Status MergeSpill(double ended);
  void Warn(const std::string& message);
  // Opens the store and begins the episode, if not done yet; false while it cannot.
  Status EnsureOpen();
  std::string where_;
  std::unique_ptr<EpisodeStore> store_;
  std::unique_ptr<EpisodeStore> spill_;  // once spilled, the rest of the episode goes here
  EpisodeInfo info_;
  std::int64_t episode_ = 0, spill_episode_ = 0;
  RecorderOptions options_;
  mutable std::mutex mu_;
  std::condition_variable wake_;
  std::vector<Frame> pending_frames_;
  std::vector<EventRecord> pending_events_;
  // The writer thread's own: what it could not write yet.
  std::vector<Frame> unsent_frames_;
  std::vector<EventRecord> unsent_events_;
  double outage_started_ = 0;
  bool stopping_ = false;
  RecorderStatus status_;
  std::optional<Error> error_;
  std::thread writer_;
};

}  // namespace deimos::record
