#pragma once
/// @file
/// The room: one session ticked at its fixed step on the server's worker threads (tick_pool.h),
/// commanded by the operator's network inputs as they arrive (tick_pacer.h; or by nobody),
/// recorded while recording is on, its state handed to a broadcast function every tick. No
/// networking here: the connections (server internals) call the methods below from the network
/// thread. Internal to the server module.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "deimos/server/http_server.h"
#include "deimos/server/protocol.h"
#include "deimos/server/tick_pacer.h"
#include "deimos/server/tick_pool.h"
#include "deimos/session/task_judge.h"
#include "deimos/session/tick.h"

namespace deimos::record {
class Recorder;
}

namespace deimos::server::internal {

class Room {
 public:
  using Broadcast = std::function<void(std::shared_ptr<const std::string> state)>;
  Room(std::unique_ptr<session::Session> session, const ServerOptions& options, ServerStats& stats);
  ~Room();
  Room(const Room&) = delete;
  Room& operator=(const Room&) = delete;

  /// Starts ticking on `pool`; each tick's state message goes to `broadcast` (from a worker).
  void Start(Broadcast broadcast, TickPool& pool);
  /// Stops ticking and finishes the episode being recorded (waits for its last commit).
  /// Idempotent; the pool must outlive it.
  void Stop();

  const session::Session& session() const { return *session_; }

  // From the network thread (any thread): what the operator and the API say.
  void OperatorJoined();
  void OperatorLeft();
  /// The operator's input message (type kInput): the tick of its slot applies it (with
  /// TickPhase::kFixed the next tick, if no newer one came first).
  void Input(ClientMessage message);
  void RequestReset();
  /// Recording on or off (and the task label of the episodes to come, when not empty).
  void SetRecording(bool on, const std::string& task);
  /// The operator's pseudonym (the leaderboard's name) for the episodes to come; empty: none.
  /// The operator leaving clears it.
  void SetPlayer(const std::string& name);
  /// A note for the episode being recorded; false (nothing kept) when none is.
  bool Annotate(const std::string& text);
  /// {"available", "record", "episode", "task", "episodes_recorded", "db"}.
  std::string RecordingJson() const;
  /// The durations of the ticks so far (ms), at most the last 100,000. Allocates.
  std::vector<double> TickTimes() const;

 private:
  /// The pool's step: the tick when it is due; when to ask again.
  TickPool::Clock::time_point Step();
  void RunTick();  // one tick, its input taken (from the tick's worker)
  void StartRecording();
  void FinishRecording();

  using Clock = std::chrono::steady_clock;
  double Now() const { return std::chrono::duration<double>(Clock::now() - epoch_).count(); }
  Clock::time_point TimeAt(double seconds) const {
    return epoch_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  }
  void WakeUp() {
    if (pool_) pool_->Wake(pool_id_);
  }

  ServerOptions options_;
  ServerStats& stats_;
  std::unique_ptr<session::Session> session_;
  TickPool* pool_ = nullptr;
  std::uint64_t pool_id_ = 0;
  Broadcast broadcast_;
  std::atomic<bool> running_{false};
  Clock::time_point epoch_ = Clock::now();  // the pacer's times are seconds since this

  mutable std::mutex mu_;  // what the network thread and the tick's worker share
  TickPacer pacer_;               // the operator's inputs waiting for their ticks
  std::int64_t next_tick_ = 0;  // the tick to run next
  bool operator_ = false, have_input_ = false, reset_requested_ = false;
  std::uint64_t operator_joins_ = 0;  // operators that joined so far: who drives, by their turn
  std::string task_, player_;
  std::vector<std::string> annotations_;  // taken by the next tick
  bool recorder_active_ = false;          // an episode is being recorded

  // The tick's (one worker at a time).
  std::int64_t tick_ = 0;     // ticks run
  std::uint64_t input_seq_ = 0;  // the last input applied
  std::string state_;
  session::Command command_;
  std::vector<std::string> notes_;
  bool drive_ = false, reset_ = false, op_ = false;  // what the tick starting took from the network's side
  std::uint64_t turn_ = 0, last_turn_ = 0;  // operator_joins_ at this tick and at the last one
  session::TaskProgress attempt_;  // the operator's attempt at the task card (options_.task_card)
  std::unique_ptr<record::Recorder> recorder_;
  std::unique_ptr<session::Commander> autonomous_;  // the robot alone (ServerOptions::autonomous)
  int autonomous_idle_ = 0;                         // ticks since it was done
  bool recording_autonomous_ = false;               // the episode being recorded is the robot's
  std::string autonomous_error_;
  // Finishing waits for the last commit (or a database that is away): never on a worker.
  struct Finisher {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::vector<Finisher> finishers_;

  mutable std::mutex times_mu_;
  std::vector<double> tick_ms_;  // ring of the last kTickTimes
  static constexpr size_t kTickTimes = 100000;
};

}  // namespace deimos::server::internal
