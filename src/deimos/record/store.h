#pragma once
/// @file
/// The episode store: where episodes go (SQLite by default; docs/recording.md has the schema),
/// and the recorder that writes to it off the tick thread.

#include <array>
#include <condition_variable>
#include <optional>
#include <cstdint>
#include <filesystem>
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

  Result<std::vector<EpisodeInfo>> List();
  Result<EpisodeInfo> Get(std::int64_t episode);
  /// Frames with first_tick <= tick <= last_tick, in tick order.
  Result<std::vector<Frame>> Frames(std::int64_t episode, std::int64_t first_tick = 0,
                                    std::int64_t last_tick = INT64_MAX);
  /// Events in the order they happened.
  Result<std::vector<EventRecord>> Events(std::int64_t episode);
  Status Delete(std::int64_t episode);
  /// Bytes the store takes for this episode (approximate for SQLite: its share of pages).
  virtual std::int64_t Bytes(std::int64_t episode) = 0;

 private:
  virtual Result<std::int64_t> DoBegin(const EpisodeInfo& info) = 0;
  virtual Status DoAppend(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) = 0;
  virtual Status DoEnd(std::int64_t episode, double ended) = 0;
  virtual Result<std::vector<EpisodeInfo>> DoList() = 0;
  virtual Result<std::vector<Frame>> DoFrames(std::int64_t episode, std::int64_t first, std::int64_t last) = 0;
  virtual Result<std::vector<EventRecord>> DoEvents(std::int64_t episode) = 0;
  virtual Status DoDelete(std::int64_t episode) = 0;
  // Sizes per episode, kept to check Append.
  struct Shape {
    size_t q, objects, furniture, arms;
  };
  std::vector<std::pair<std::int64_t, Shape>> shapes_;
};

/// Opens (or creates) a SQLite episode file: WAL journal, synchronous=NORMAL (a crash of the
/// process loses nothing committed; a power cut may lose the last commits). Errors: the file is
/// not SQLite, or is SQLite but not a Deimos store, or is of a newer schema.
Result<std::unique_ptr<EpisodeStore>> OpenSqliteStore(const std::filesystem::path& path);

/// Records one episode from the tick thread: Add() only moves the frame into a buffer; a writer
/// thread commits what has come every `flush_seconds`, so a killed process loses at most that
/// much (plus the frame being written).
class Recorder {
 public:
  static Result<std::unique_ptr<Recorder>> Start(std::unique_ptr<EpisodeStore> store, const EpisodeInfo& info,
                                                 double flush_seconds = 0.25);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// From the tick thread. Never blocks on the database.
  void Add(Frame frame, std::vector<EventRecord> events);
  /// Writes what is left and marks the episode complete. Returns the first write error, if any.
  Status Finish(double ended);
  std::int64_t episode() const { return episode_; }
  std::int64_t frames_written() const;

 private:
  Recorder() = default;
  void Run();
  std::unique_ptr<EpisodeStore> store_;
  std::int64_t episode_ = 0;
  double flush_seconds_ = 0.25;
  mutable std::mutex mu_;
  std::condition_variable wake_;
  std::vector<Frame> pending_frames_;
  std::vector<EventRecord> pending_events_;
  bool stopping_ = false;
  std::int64_t written_ = 0;
  std::optional<Error> error_;
  std::thread writer_;
};

}  // namespace deimos::record
