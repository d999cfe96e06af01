#include "deimos/server/room.h"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"
#include "deimos/session/task_judge.h"

namespace deimos::server::internal {

Room::Room(std::unique_ptr<session::Session> session, const ServerOptions& options, ServerStats& stats)
    : options_(options),
      stats_(stats),
      session_(std::move(session)),
      pacer_(1.0 / session_->rate(), options.tick_phase, 0.0, options.input_grace),
      task_(options.task),
      attempt_(session::TaskProgress::Of(options.task_card)) {
  stats_.record = options.record && !options.record_db.empty();
}

Room::~Room() { Stop(); }

void Room::Start(Broadcast broadcast, TickPool& pool) {
  {
    std::lock_guard lock(mu_);
    epoch_ = Clock::now();  // tick 0 now
  }
  state_.reserve(4096);
  {
    std::lock_guard lock(times_mu_);
    tick_ms_.reserve(kTickTimes);
  }
  broadcast_ = std::move(broadcast);
  running_ = true;
  pool_ = &pool;
  pool_id_ = pool.Add([this] { return Step(); });
}

void Room::Stop() {
  {
    std::lock_guard lock(mu_);
    running_ = false;
  }
  if (pool_) pool_->Remove(pool_id_);
  pool_ = nullptr;
  if (recorder_) FinishRecording();
  for (Finisher& f : finishers_) f.thread.join();
  finishers_.clear();
}

void Room::OperatorJoined() {
  {
    std::lock_guard lock(mu_);
    operator_ = true;
    ++operator_joins_;
    have_input_ = false;  // the robot waits for the new operator's first input
    pacer_.Unlock();      // their first input locks the ticks to their cadence
  }
  WakeUp();
}

void Room::OperatorLeft() {
  {
    std::lock_guard lock(mu_);
    operator_ = false;
    player_.clear();
    have_input_ = false;  // the robot freezes until an operator sends again
    pacer_.Unlock();      // the world goes on at the wall clock's ticks
  }
  WakeUp();
}

void Room::Input(ClientMessage message) {
  {
    std::lock_guard lock(mu_);
    if (!operator_) return;  // left meanwhile
    pacer_.Arrive(Now(), next_tick_, std::move(message));
  }
  WakeUp();
}

TickPool::Clock::time_point Room::Step() {
  double due;
  {
    std::unique_lock lock(mu_);
    if (!running_) return Clock::time_point::max();
    const double start = pacer_.StartTime(tick_);
    const double now = Now();
    if (now < start) return TimeAt(start);  // woken by an input that is not yet this tick's
    due = pacer_.DueTime(tick_);
    if (const ClientMessage* input = pacer_.Start(tick_, now)) {
      command_.input = input->input;
      input_seq_ = input->seq;
      have_input_ = true;
    }
    stats_.input_ticks = pacer_.input_ticks();
    stats_.late_ticks = pacer_.late_ticks();
    next_tick_ = tick_ + 1;  // what comes while this one runs is for the next
    op_ = operator_;
    turn_ = operator_joins_;
    drive_ = op_ && have_input_;
    reset_ = reset_requested_;
    reset_requested_ = false;
  }
  RunTick();
  // Its deadline: done before the next is due (a worker that came late, a tick that took long).
  if (Now() - due > 1.0 / session_->rate()) ++stats_.missed_ticks;
  std::lock_guard lock(mu_);
  return TimeAt(pacer_.StartTime(tick_));
}

void Room::SetPlayer(const std::string& name) {
  std::lock_guard lock(mu_);
  player_ = name;
}

void Room::RequestReset() {
  std::lock_guard lock(mu_);
  reset_requested_ = true;
}

void Room::SetRecording(bool on, const std::string& task) {
  std::lock_guard lock(mu_);
  if (!task.empty()) task_ = task;
  stats_.record = on && !options_.record_db.empty();
}

bool Room::Annotate(const std::string& text) {
  std::lock_guard lock(mu_);
  if (!recorder_active_) return false;
  annotations_.push_back(text);
  return true;
}

std::string Room::RecordingJson() const {
  std::lock_guard lock(mu_);
  const std::int64_t episode = stats_.recording.load();
  return nlohmann::json{{"available", !options_.record_db.empty()},
                        {"record", stats_.record.load()},
                        {"episode", episode > 0 ? nlohmann::json(episode) : nlohmann::json()},
                        {"task", task_},
                        {"episodes_recorded", stats_.episodes_recorded.load()},
                        {"db", record::Redacted(options_.record_db)}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::vector<double> Room::TickTimes() const {
  std::lock_guard lock(times_mu_);
  return tick_ms_;
}

void Room::StartRecording() {
  record::RecorderOptions o;
  o.spill = options_.spill_dir / ("deimos-spill-" + std::to_string(std::time(nullptr)) + ".db");
  o.warn = [](const std::string& m) { std::fprintf(stderr, "deimos serve: recording: %s\n", m.c_str()); };
  std::string label, player;
  {
    std::lock_guard lock(mu_);
    label = task_;
    if (recording_autonomous_) label = label.empty() ? "robot" : label + "-robot";
    if (!recording_autonomous_) player = player_;
  }
  record::EpisodeInfo info = session::EpisodeInfoOf(*session_, label, options_.software);
  info.player = player;
  recorder_ = record::Recorder::Open(options_.record_db, info, std::move(o));
}

void Room::FinishRecording() {
  const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::erase_if(finishers_, [](Finisher& f) {
    if (!f.done->load()) return false;
    f.thread.join();
    return true;
  });
  // An attempt at the task that was not done by the end of its episode (the operator left, the
  // world was reset, recording was switched off): its outcome says so, with the score so far.
  if (!recording_autonomous_ && attempt_.started() && !attempt_.done() && !attempt_.already_done()) {
    recorder_->SetOutcome("unfinished", attempt_.ScoreJson(*session_));
  }
  auto done = std::make_shared<std::atomic<bool>>(false);
  finishers_.push_back({std::thread([r = std::move(recorder_), now, done] {
                          if (Status s = r->Finish(now); !s.ok()) {
                            std::fprintf(stderr, "deimos serve: recording: %s\n", s.error().message.c_str());
                          }
                          *done = true;
                        }),
                        done});
  stats_.recording = 0;
  ++stats_.episodes_recorded;
}

void Room::RunTick() {
  const bool drive = drive_, op = op_;
  bool reset = reset_;
  std::int64_t& tick = tick_;
  session::Command& command = command_;
  std::vector<std::string>& notes = notes_;
  std::string& state = state_;
  // The robot alone, while nobody drives: a run from the world's start, a pause, again.
  bool autonomous = false;
  if (options_.autonomous && !drive) {
    if (reset) autonomous_.reset();
    if (autonomous_ && autonomous_->done()) {
      if (++autonomous_idle_ > static_cast<int>(options_.autonomous_pause * session_->rate())) {
        autonomous_.reset();
        reset = true;  // a fresh world for the next run (and a new episode)
      }
    } else if (!autonomous_ && !reset) {
      auto made = options_.autonomous(*session_);
      if (made.ok()) {
        autonomous_ = std::move(made).value();
        autonomous_idle_ = 0;
      } else if (autonomous_error_.empty()) {
        autonomous_error_ = made.error().message;
        std::fprintf(stderr, "deimos serve: the robot cannot act alone: %s\n", autonomous_error_.c_str());
      }
    }
    autonomous = autonomous_ && !autonomous_->done();
  }
  if (autonomous && drive) autonomous = false;
  const auto t0 = Clock::now();
  // Another operator's turn (one left and the next came between two ticks): their own episode
  // and their own attempt at the task.
  if (turn_ != last_turn_) {
    if (recorder_ && !recording_autonomous_) FinishRecording();
    attempt_ = session::TaskProgress::Of(options_.task_card);
    if (options_.fresh_world_per_operator && last_turn_ > 0) session_->Reset();  // a kitchen as it was, for them
    last_turn_ = turn_;
  }
  // An episode per operator session: from the first input to the disconnect (or until
  // recording is switched off). The store is opened by the recorder's own thread.
  if (!options_.record_db.empty()) {
    const bool want = (drive || autonomous) && stats_.record.load();
    if (recorder_ && recording_autonomous_ != autonomous) FinishRecording();  // who drives changed: a new episode
    recording_autonomous_ = autonomous;
    if (want && !recorder_) {
      StartRecording();
    } else if (!want && recorder_) {
      FinishRecording();
    }
  }
  const char* recording_state = nullptr;
  if (recorder_) {
    const record::RecorderStatus rs = recorder_->status();
    stats_.recording = rs.episode;
    recording_state = rs.state == record::RecorderStatus::State::kRecording   ? (rs.episode > 0 ? "recording" : "starting")
                      : rs.state == record::RecorderStatus::State::kBuffering ? "buffering"
                                                                              : "spilled";
  } else if (!options_.record_db.empty()) {
    recording_state = stats_.record.load() ? "ready" : "paused";  // what a switch in the client shows
  }
  if (reset) {
    if (recorder_) FinishRecording();  // a new world, a new episode (the tick count starts again)
    session_->Reset();
  }
  // The session's clock, not the client's, times the mapping.
  command.input.time = static_cast<double>(tick + 1) / session_->rate();
  command.source = drive ? session::Command::Source::kOperator : session::Command::Source::kNone;
  {
    std::lock_guard lock(mu_);
    notes.swap(annotations_);
  }
  if (autonomous) {
    autonomous_->Next(*session_, command);  // sets kRobot and the robot's own command
    autonomous_->TakeNotes(notes);
  }
  // The operator's attempt at the world's task: from their first input (or a reset) on,
  // judged by the simulation; when it is done, the score goes into the episode.
  if (drive && (!attempt_.started() || reset)) attempt_.Start(*session_);
  if (!op && attempt_.started()) attempt_ = session::TaskProgress::Of(options_.task_card);
  // No operator (or none sent yet): the robot stays, the world goes on, nothing is recorded.
  session::RunTick(*session_, command, recorder_.get(), notes);
  notes.clear();
  if (drive && attempt_.Update(*session_)) {
    const std::string score = attempt_.ScoreJson(*session_);
    if (recorder_) recorder_->SetOutcome("success", score);  // judged by the simulation
    std::lock_guard lock(mu_);
    annotations_.push_back(score);  // the next tick's
  }
  ++tick;
  {
    std::lock_guard lock(mu_);
    recorder_active_ = recorder_ != nullptr;
  }
  StateJson(*session_, tick, input_seq_, op, state, recorder_ ? stats_.recording.load() : 0, recording_state, &attempt_);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  stats_.last_tick_ms = ms;
  {
    std::lock_guard lock(times_mu_);
    if (tick_ms_.size() < kTickTimes) {
      tick_ms_.push_back(ms);
    } else {
      tick_ms_[static_cast<size_t>(tick) % kTickTimes] = ms;
    }
  }
  stats_.ticks = tick;
  broadcast_(std::make_shared<const std::string>(state));
}

}  // namespace deimos::server::internal
