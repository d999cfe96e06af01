#pragma once
/// @file
/// The Recorder: an episode written from a tick thread that must never wait. Frames go to a
/// writer thread that commits them in batches, rides out a database that goes away (buffering,
/// then spilling into a local SQLite file) and puts a spill back when the database returns.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "deimos/record/store.h"

namespace deimos::record {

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
  /// How the attempt at the episode's task ended and its score (EpisodeStore::EndEpisode),
  /// written when it finishes. From any thread.
  void SetOutcome(std::string outcome, std::string score);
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
  Status EndIn(EpisodeStore& store, std::int64_t episode, double ended);  // with the outcome
  void Warn(const std::string& message);
  // Opens the store and begins the episode, if not done yet; false while it cannot.
  Status EnsureOpen();
  std::string where_;
  std::unique_ptr<EpisodeStore> store_;
  std::unique_ptr<EpisodeStore> spill_;  // once spilled, the rest of the episode goes here
  EpisodeInfo info_;
  std::string outcome_, score_;  // under mu_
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
