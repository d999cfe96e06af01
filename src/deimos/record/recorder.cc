// The recorder: frames from the tick thread into a buffer, a writer thread into the store; while
// the database is away the frames wait, and past a bound they go on in a local SQLite file.
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>

#include "deimos/record/recorder.h"
#include "deimos/record/store.h"

namespace deimos::record {

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

std::string DefaultSpill(std::int64_t episode) {
  const std::time_t t = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&t));
  return "deimos-spill-" + std::to_string(episode) + "-" + stamp + ".db";
}

void WarnOnStderr(const std::string& m) { std::cerr << "deimos: recording: " << m << "\n"; }

}  // namespace

Result<std::unique_ptr<Recorder>> Recorder::Start(std::unique_ptr<EpisodeStore> store, const EpisodeInfo& info,
                                                  RecorderOptions options) {
  auto id = store->BeginEpisode(info);
  if (!id.ok()) return id.error();
  auto r = std::unique_ptr<Recorder>(new Recorder());
  r->where_ = store->Where();
  r->store_ = std::move(store);
  r->info_ = info;
  r->episode_ = *id;
  r->status_.episode = *id;
  r->options_ = std::move(options);
  if (!r->options_.warn) r->options_.warn = WarnOnStderr;
  r->writer_ = std::thread([p = r.get()] { p->Run(); });
  return r;
}

std::unique_ptr<Recorder> Recorder::Open(const std::string& where, const EpisodeInfo& info, RecorderOptions options) {
  auto r = std::unique_ptr<Recorder>(new Recorder());
  r->where_ = where;
  r->info_ = info;
  r->options_ = std::move(options);
  if (!r->options_.warn) r->options_.warn = WarnOnStderr;
  r->writer_ = std::thread([p = r.get()] { p->Run(); });
  return r;
}

Status Recorder::EnsureOpen() {
  if (store_ || spill_) return {};
  auto store = OpenStore(where_);
  Result<std::int64_t> id = store.ok() ? (*store)->BeginEpisode(info_) : Result<std::int64_t>(store.error());
  if (id.ok()) {
    where_ = (*store)->Where();
    store_ = std::move(store).value();
    std::lock_guard lock(mu_);
    episode_ = *id;
    status_.episode = *id;
    return {};
  }
  if (id.error().code == ErrorCode::kUnavailable) return id.error();
  // The store refuses the episode for good (not ours, a newer schema, ...): keep it elsewhere.
  Spill(id.error().message);
  if (spill_) return {};
  return Error{ErrorCode::kUnavailable, id.error().message};
}

void Recorder::Add(Frame frame, std::vector<EventRecord> events) {
  std::lock_guard lock(mu_);
  pending_frames_.push_back(std::move(frame));
  for (EventRecord& e : events) pending_events_.push_back(std::move(e));
}

void Recorder::Warn(const std::string& message) {
  {
    std::lock_guard lock(mu_);
    status_.message = message;
  }
  options_.warn(message);
}

void Recorder::Spill(const std::string& why) {
  const std::filesystem::path file = options_.spill.empty() ? std::filesystem::path(DefaultSpill(episode_)) : options_.spill;
  auto spill = OpenSqliteStore(file);
  EpisodeInfo info = info_;
  info.task += " [continued from " + where_ + (episode_ > 0 ? " episode " + std::to_string(episode_) : std::string()) + "]";
  auto id = spill.ok() ? (*spill)->BeginEpisode(info) : Result<std::int64_t>(spill.error());
  if (!id.ok()) {
    // Nowhere to put the frames: keep them in memory and say so; Finish() reports it.
    Warn(why + "; spilling to " + file.string() + " failed too (" + id.error().message + "): " +
         std::to_string(unsent_frames_.size()) + " frames are held in memory only");
    return;
  }
  spill_ = std::move(spill).value();
  spill_episode_ = *id;
  {
    std::lock_guard lock(mu_);
    status_.state = RecorderStatus::State::kSpilled;
    status_.episode = spill_episode_;
  }
  Warn(why + ": " + (episode_ > 0 ? "the rest of episode " + std::to_string(episode_) : std::string("the episode")) +
       " goes to " + file.string() + " (episode " + std::to_string(spill_episode_) + ", from tick " +
       (unsent_frames_.empty() ? std::string("?") : std::to_string(unsent_frames_.front().tick)) +
       "); it goes back into " + where_ + " by itself if that returns before the episode ends");
}

bool Recorder::Flush(bool last) {
  if (unsent_frames_.empty() && unsent_events_.empty() && (store_ || spill_)) return true;
  Status s = EnsureOpen();
  if (s.ok()) {
    EpisodeStore& target = spill_ ? *spill_ : *store_;
    const std::int64_t episode = spill_ ? spill_episode_ : episode_;
    s = target.Append(episode, unsent_frames_, unsent_events_);
  }
  const std::int64_t n = static_cast<std::int64_t>(unsent_frames_.size());
  if (s.ok()) {
    bool recovered = false;
    {
      std::lock_guard lock(mu_);
      status_.written += n;
      status_.buffered = 0;
      recovered = status_.state == RecorderStatus::State::kBuffering;
      if (recovered) status_.state = RecorderStatus::State::kRecording;
    }
    if (recovered) {
      Warn(where_ + " is back after " + std::to_string(static_cast<int>(Now() - outage_started_ + 0.5)) +
           " s: " + std::to_string(n) + " buffered frames written, none lost");
    }
    unsent_frames_.clear();
    unsent_events_.clear();
    return true;
  }
  if (s.error().code != ErrorCode::kUnavailable || spill_) {
    // Not an outage (or the spill file itself failed): these frames cannot be written.
    std::lock_guard lock(mu_);
    if (!error_) error_ = Error{s.error().code, s.error().message + " (" + std::to_string(n) + " frames lost)"};
    unsent_frames_.clear();
    unsent_events_.clear();
    return true;
  }
  bool first = false;
  {
    std::lock_guard lock(mu_);
    first = status_.state != RecorderStatus::State::kBuffering;
    status_.state = RecorderStatus::State::kBuffering;
    status_.buffered = n;
  }
  if (first) {
    outage_started_ = Now();
    Warn(s.error().message + ": buffering frames until it is back (up to " +
         std::to_string(static_cast<int>(options_.max_buffer_seconds)) + " s)");
  }
  const double buffered_seconds = n / std::max(1.0, info_.rate);
  if (last) {
    Spill(where_ + " was still unreachable when the episode ended");
  } else if (buffered_seconds > options_.max_buffer_seconds) {
    Spill(where_ + " has been unreachable for " + std::to_string(static_cast<int>(Now() - outage_started_)) +
          " s and " + std::to_string(n) + " frames are waiting");
  }
  if (spill_) return Flush(false);
  return false;
}

void Recorder::Run() {
  for (;;) {
    bool stopping;
    {
      std::unique_lock lock(mu_);
      wake_.wait_for(lock, std::chrono::duration<double>(options_.flush_seconds), [&] { return stopping_; });
      for (Frame& f : pending_frames_) unsent_frames_.push_back(std::move(f));
      for (EventRecord& e : pending_events_) unsent_events_.push_back(std::move(e));
      pending_frames_.clear();
      pending_events_.clear();
      stopping = stopping_;
      if (status_.state == RecorderStatus::State::kBuffering) {
        status_.buffered = static_cast<std::int64_t>(unsent_frames_.size());
      }
    }
    const bool empty = Flush(false);
    if (stopping) {
      if (!empty) Flush(true);
      return;
    }
  }
}

Status Recorder::MergeSpill(double ended) {
  const std::string file = spill_->Where();
  if (!store_) {  // never reached: perhaps it is there now
    auto store = OpenStore(where_);
    auto id = store.ok() ? (*store)->BeginEpisode(info_) : Result<std::int64_t>(store.error());
    if (!id.ok()) {
      Warn("the episode stays in " + file + " (" + id.error().message + ")");
      return {};
    }
    store_ = std::move(store).value();
    std::lock_guard lock(mu_);
    episode_ = *id;
  }
  // What was spilled, back into the database's episode; a retry after a lost connection does
  // not write a frame twice (the store resynchronises).
  auto merged = AppendEpisode(*spill_, spill_episode_, *store_, episode_);
  const std::int64_t copied = merged.ok() ? *merged : 0;
  Status s = merged.ok() ? Status{} : Status(merged.error());
  if (s.ok()) s = EndIn(*store_, episode_, ended);
  if (!s.ok()) {
    Warn("the spilled part of episode " + std::to_string(episode_) + " stays in " + file + " (" + s.error().message +
         "); bring it back with: deimos episodes --db " + file + " copy " + std::to_string(spill_episode_) + " --to " +
         where_ + " --into " + std::to_string(episode_));
    return {};
  }
  spill_.reset();
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(file + suffix, ec);
  {
    std::lock_guard lock(mu_);
    status_.state = RecorderStatus::State::kRecording;
    status_.episode = episode_;
  }
  Warn(where_ + " is back: the " + std::to_string(copied) + " spilled frames are in episode " + std::to_string(episode_) +
       " again, which is complete; " + file + " removed");
  return {};
}

std::int64_t Recorder::episode() const {
  std::lock_guard lock(mu_);
  return episode_;
}

std::int64_t Recorder::frames_written() const {
  std::lock_guard lock(mu_);
  return status_.written;
}

RecorderStatus Recorder::status() const {
  std::lock_guard lock(mu_);
  return status_;
}

Status Recorder::Finish(double ended) {
  if (writer_.joinable()) {
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    wake_.notify_all();
    writer_.join();
  }
  if (!unsent_frames_.empty()) {
    return Error{ErrorCode::kIo, "episode " + std::to_string(episode_) + ": " + std::to_string(unsent_frames_.size()) +
                                     " frames could be written neither to " + where_ + " nor to a spill file"};
  }
  if (error_) return *error_;
  if (spill_) {
    if (Status s = EndIn(*spill_, spill_episode_, ended); !s.ok()) return s;
    return MergeSpill(ended);
  }
  if (!store_) return {};  // never opened, and nothing came
  return EndIn(*store_, episode_, ended);
}

void Recorder::SetOutcome(std::string outcome, std::string score) {
  std::lock_guard lock(mu_);
  outcome_ = std::move(outcome);
  score_ = std::move(score);
}

Status Recorder::EndIn(EpisodeStore& store, std::int64_t episode, double ended) {
  std::string outcome, score;
  {
    std::lock_guard lock(mu_);
    outcome = outcome_;
    score = score_;
  }
  return store.EndEpisode(episode, ended, outcome, score);
}

Recorder::~Recorder() {
  if (writer_.joinable()) {
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    wake_.notify_all();
    writer_.join();
  }
}

}  // namespace deimos::record
