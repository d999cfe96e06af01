#pragma once
/// @file
/// The episode store: where episodes go (SQLite by default; docs/recording.md has the schema),
/// and the recorder that writes to it off the tick thread.

#include <condition_variable>
#include <optional>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <map>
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
  /// Marks the episode complete at `ended` (s since the epoch), with how the attempt at its
  /// task ended (EpisodeInfo::outcome: "success", "unfinished" or empty) and its score (a JSON
  /// object, or empty). Errors: another outcome, a score that is not a JSON object.
  Status EndEpisode(std::int64_t episode, double ended, const std::string& outcome = "", const std::string& score = "");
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
  virtual Status DoEnd(std::int64_t episode, double ended, const std::string& outcome, const std::string& score) = 0;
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
  // The same for the episodes read so far: Frames() checks each frame's shape against them.
  std::map<std::int64_t, Shape> read_shapes_;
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


}  // namespace deimos::record
