#include "deimos/server/tick_pacer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace deimos::server::internal {

TickPacer::TickPacer(double period, TickPhase phase, double now, double grace_periods)
    : period_(period), phase_(phase), grace_(grace_periods), w0_(now), floor_base_(now), floor_since_(now) {}

void TickPacer::Arrive(double now, std::int64_t next, ClientMessage message) {
  std::int64_t slot = next;
  if (phase_ == TickPhase::kInput) {
    const double t = message.input.time;
    slot = locked_ ? std::llround((t - c0_) / period_) : next;
    if (!locked_ || std::llabs(slot - next) > kRelockSlots) {
      // The first input (or a client clock far off the ticks): its slot is the next tick (or
      // the last one given, so that slots stay in order), whose start moves to now, never
      // further ahead of the wall clock than the floor.
      slot = locked_ ? std::max(next, last_slot_) : next;
      c0_ = t - static_cast<double>(slot) * period_;
      w0_ = std::max(now - static_cast<double>(next) * period_, Floor(now));
      locked_ = true;
      late_in_a_row_ = 0;
    }
    slot = std::max(slot, last_slot_);
    last_slot_ = slot;
  }
  inputs_.push_back({slot, now, std::move(message)});
  if (inputs_.size() > kMaxWaiting) inputs_.pop_front();
}

void TickPacer::Unlock() {
  locked_ = false;
  late_in_a_row_ = 0;
  last_slot_ = 0;
  inputs_.clear();
}

double TickPacer::StartTime(std::int64_t tick) const { return Ready(tick) ? Earliest(tick) : Deadline(tick); }

double TickPacer::DueTime(std::int64_t tick) const {
  if (!Ready(tick)) return Deadline(tick);
  const auto first = std::find_if(inputs_.begin(), inputs_.end(), [&](const Pending& p) { return p.slot >= tick; });
  return std::max(Earliest(tick), first->arrived);
}

const ClientMessage* TickPacer::Start(std::int64_t tick, double now) {
  const bool ready = Ready(tick);
  const auto own = std::find_if(inputs_.begin(), inputs_.end(), [&](const Pending& p) { return p.slot == tick; });
  const bool has_own = ready && own != inputs_.end();
  Started(tick, now, !ready ? How::kDeadline : has_own ? How::kOwnInput : How::kLaterInput, has_own ? own->arrived : now);
  bool taken = false;
  auto take = [&](Pending& p) {
    current_ = std::move(p.message);
    taken = true;
  };
  if (phase_ == TickPhase::kFixed) {  // the newest, whenever it came
    if (!inputs_.empty()) take(inputs_.back());
    inputs_.clear();
    return taken ? &current_ : nullptr;
  }
  while (!inputs_.empty() && inputs_.front().slot < tick) {
    take(inputs_.front());
    inputs_.pop_front();
  }
  if (!inputs_.empty() && inputs_.front().slot == tick) {
    take(inputs_.front());
    inputs_.pop_front();
  }
  return taken ? &current_ : nullptr;
}

void TickPacer::Started(std::int64_t tick, double now, How how, double arrived) {
  if (locked_ && how != How::kDeadline) {
    ++input_ticks_;
    late_in_a_row_ = 0;
    if (how == How::kLaterInput) return;  // its time says nothing of the client's phase
    const double slew = std::clamp(kSlewGain * (arrived - Nominal(tick)), -kMaxSlew * period_, kMaxSlew * period_);
    w0_ = std::max(w0_ + slew, Floor(now));
    return;
  }
  if (locked_) {
    ++late_ticks_;
    if (++late_in_a_row_ >= kStalled) locked_ = false;  // the client stalled: its next input locks anew
  }
  if (now - Nominal(tick) > 10 * period_) {  // fell far behind (a debugger, a suspend): do not race to catch up
    w0_ = now - static_cast<double>(tick) * period_;
    floor_base_ = w0_;
    floor_since_ = now;
  }
}

}  // namespace deimos::server::internal
