#pragma once
/// @file
/// When a room's ticks run, and which of the operator's inputs each applies (docs/protocol.md,
/// "Input as it arrives"). No threads and no clock of its own: times are given (seconds on one
/// monotonic clock), so the tests drive it with made-up arrival times. Internal to the server.
///
/// Tick k has a nominal time N_k = w0 + k·period. With TickPhase::kFixed it runs at N_k and
/// applies the newest input that came before (the loop of issue 7). With TickPhase::kInput
/// the operator's inputs are put in slots by their own clock, the message's `t`: the first
/// input after the operator joins goes to the next tick and fixes the client clock's offset,
/// each later one to the tick nearest its `t`. Tick k runs as soon as an input of slot k or
/// later has come (never more than one period before N_k, so a client cannot run the world
/// fast), or at N_k + grace when none has (the client stalled; the world goes on). After each
/// tick its own input started, the grid is slewed towards that input's arrival (a tenth of
/// the difference, at most 1 % of a period per tick, so that it settles on the middle of a
/// jittered or bunched stream; in all never more than 0.1 s plus 0.1 % of the time since the
/// room began ahead of the wall clock, whatever a client does): the ticks lock onto the
/// client's cadence, so the arrival of an input is the start of its tick. Which input a tick
/// applies depends only on the inputs' `t`, never on when they arrived (Start(): the first of
/// slot k, else the last before it), so the same input stream gives the same episode however
/// the network bunched it.

#include <cstdint>
#include <deque>

#include "deimos/server/client_message.h"
#include "deimos/server/http_server.h"

namespace deimos::server::internal {

class TickPacer {
 public:
  /// `now`: the time of tick 0's nominal start.
  TickPacer(double period, TickPhase phase, double now, double grace_periods = 1.5);

  TickPhase phase() const { return phase_; }
  /// True while the ticks follow an operator's inputs (kInput, after the first input).
  bool locked() const { return locked_; }

  /// The operator's input `message` (client time `message.input.time`) arrives at `now`
  /// while tick `next` is the next to run. The first input after Unlock() locks the pacer:
  /// its slot is `next`. Slots never go down (a client clock that steps back stays in its last
  /// slot); a client clock more than a second off the ticks locks anew. At most 256 inputs
  /// wait; beyond, the oldest go (a client sending far ahead of the ticks).
  void Arrive(double now, std::int64_t next, ClientMessage message);
  /// The operator left (or joined): the waiting inputs go, the ticks go back to the fixed
  /// grid; the next input locks anew.
  void Unlock();

  /// When tick `tick` may start, from what has arrived: as soon as an input of its slot or a
  /// later one has (the stream is in order, so every earlier one has too), but not before
  /// N_k − period; at N_k + grace when none has (kFixed, or nothing locked: at N_k).
  double StartTime(std::int64_t tick) const;
  /// When tick `tick` became due: StartTime(), or later when the input that lets it start
  /// came later than that (what a tick's deadline counts from: it should be done a period after).
  double DueTime(std::int64_t tick) const;
  /// Tick `tick` starts at `now`: the input it applies, or null to keep the last one. kFixed:
  /// the newest that came. kInput: the first of its slot; without one, the last of the slots
  /// before (a late one, or the second of a slot when the client sends faster than the
  /// ticks). Later slots wait. The pointer lives until the next call.
  const ClientMessage* Start(std::int64_t tick, double now);

  /// Ticks started by an input's arrival, and ticks that started at their deadline while an
  /// operator's inputs were locked (their input was late, or the client stalled).
  std::uint64_t input_ticks() const { return input_ticks_; }
  std::uint64_t late_ticks() const { return late_ticks_; }

 private:
  double Nominal(std::int64_t k) const { return w0_ + static_cast<double>(k) * period_; }
  double Earliest(std::int64_t k) const { return locked_ ? Nominal(k) - period_ : Nominal(k); }
  double Deadline(std::int64_t k) const { return locked_ ? Nominal(k) + grace_ * period_ : Nominal(k); }
  bool Ready(std::int64_t k) const { return locked_ && !inputs_.empty() && inputs_.back().slot >= k; }
  // What started a tick: the arrival of its own input (of its slot), of a later slot's input
  // (its own slot has none: a client sending slower than the ticks), or its deadline.
  enum class How { kOwnInput, kLaterInput, kDeadline };
  void Started(std::int64_t tick, double now, How how, double arrived);
  // The earliest w0_ may be at `now`: how far ahead of the wall clock the ticks may run.
  double Floor(double now) const { return floor_base_ - kMaxLead - kMaxRateGain * (now - floor_since_); }

  static constexpr double kMaxLead = 0.1;        // s
  static constexpr double kMaxRateGain = 1e-3;   // of the wall clock's rate
  static constexpr double kMaxSlew = 0.01;       // of a period, per tick
  static constexpr double kSlewGain = 0.1;       // of the phase error, per tick
  static constexpr int kStalled = 3;             // late ticks in a row: the client stalled, lock anew
  static constexpr std::int64_t kRelockSlots = 90;  // a client clock this many ticks off: lock anew
  static constexpr size_t kMaxWaiting = 256;

  double period_;
  TickPhase phase_;
  double grace_;
  double w0_;              // N_k = w0_ + k·period
  double floor_base_, floor_since_;  // the wall-clock grid (w0) and when it was set: start, or a fall far behind
  bool locked_ = false;
  double c0_ = 0;          // the client time of slot 0
  std::int64_t last_slot_ = 0;
  int late_in_a_row_ = 0;
  struct Pending {
    std::int64_t slot;
    double arrived;
    ClientMessage message;
  };
  std::deque<Pending> inputs_;  // come, not yet taken by a tick, in order
  ClientMessage current_;       // the one Start() returned last
  std::uint64_t input_ticks_ = 0, late_ticks_ = 0;
};

}  // namespace deimos::server::internal
