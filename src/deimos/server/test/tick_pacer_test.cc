// The tick pacer on made-up arrival times: when ticks start and which input each applies, for
// clients at 72, 90 and 120 Hz, bunched and jittered networks, a stalled client, a drifting
// clock and a client whose clock races. No threads, no wall clock: the times are the test's.
#include "deimos/server/tick_pacer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace deimos::server::internal {
namespace {

constexpr double kPeriod = 1.0 / 90;

struct Arrival {
  double wall;  // when it reaches the server
  double t;     // the client's clock in the message
};

struct Ticks {
  std::vector<std::uint64_t> applied;  // per tick: the seq of the input it applied (0: none yet)
  std::vector<double> start;           // per tick: when it started
  std::vector<double> wait;            // per input a tick took as its own: tick start − arrival
  std::uint64_t late = 0;
};

// The room's loop: a tick starts when the pacer says (never before the last one is done, which
// takes `compute` s), inputs arrive meanwhile; input i has seq i + 1.
Ticks Simulate(TickPhase phase, const std::vector<Arrival>& in, double until, double compute = 0.4e-3) {
  TickPacer pacer(kPeriod, phase, 0.0);
  Ticks run;
  size_t i = 0;
  double now = 0;  // the previous tick's end, or the last arrival handled
  std::uint64_t current = 0;
  for (std::int64_t tick = 0;;) {
    const double at = std::max(now, pacer.StartTime(tick));
    if (i < in.size() && in[i].wall <= at) {
      ClientMessage m;
      m.seq = i + 1;
      m.input.time = in[i].t;
      now = std::max(now, in[i].wall);
      pacer.Arrive(in[i].wall, tick, m);
      ++i;
      continue;
    }
    if (at > until) break;
    if (const ClientMessage* m = pacer.Start(tick, at); m && m->seq != current) {
      current = m->seq;
      run.wait.push_back(at - in[current - 1].wall);
    }
    run.applied.push_back(current);
    run.start.push_back(at);
    now = at + compute;
    ++tick;
  }
  run.late = pacer.late_ticks();
  return run;
}

// A client sending every `interval` s from wall time `first`, its clock `offset` off the
// server's and running `rate` times as fast; each arrival shifted by up to ±`jitter` s.
std::vector<Arrival> Stream(double first, double interval, double seconds, double jitter = 0, double offset = 1234.5,
                            double rate = 1, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> j(-jitter, jitter);
  std::vector<Arrival> out;
  for (double w = first; w < first + seconds; w += interval) out.push_back({w, offset + rate * w});
  for (Arrival& a : out) a.wall += j(rng);
  std::stable_sort(out.begin(), out.end(), [](const Arrival& a, const Arrival& b) { return a.wall < b.wall; });
  return out;  // in order, as over one TCP stream (the clock stays the sender's)
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(TickPacerTest, At90HzEveryInputStartsItsOwnTickAsItArrivesWhateverThePhase) {
  for (double phase : {0.05, 0.5, 0.95}) {
    SCOPED_TRACE(phase);
    const Ticks input = Simulate(TickPhase::kInput, Stream(0.2 + phase * kPeriod, kPeriod, 10, 0.002), 10.15);
    ASSERT_GT(input.wait.size(), 880u);
    EXPECT_LE(Quantile(input.wait, 1.0), 0.4e-3 + 1e-9) << "at most the rest of the tick before it";
    EXPECT_EQ(input.late, 0u);
    const Ticks fixed = Simulate(TickPhase::kFixed, Stream(0.2 + phase * kPeriod, kPeriod, 10, 0.002), 10.15);
    EXPECT_GT(Quantile(fixed.wait, 0.99), 0.002) << "the fixed grid makes inputs wait for the next tick";
    // The world runs at the wall clock's rate either way.
    EXPECT_NEAR(static_cast<double>(input.start.size()), 10.15 * 90, 2);
    EXPECT_NEAR(static_cast<double>(fixed.start.size()), 10.15 * 90, 2);
  }
}

TEST(TickPacerTest, TheSameInputStreamGivesTheSameTicksHoweverTheNetworkBunchesIt) {
  // The client's clock says 90 Hz; the network delivers them paced, jittered by up to ±0.6 of
  // a period, or in threes.
  const std::vector<Arrival> paced = Stream(0.3, kPeriod, 5);
  std::vector<Arrival> jittered = Stream(0.3, kPeriod, 5, 0.6 * kPeriod, 1234.5, 1, 7);
  for (size_t i = 0; i < jittered.size(); ++i) jittered[i].t = paced[i].t;  // the same stream, other arrivals
  std::vector<Arrival> bunched = paced;
  for (size_t i = 0; i < bunched.size(); ++i) bunched[i].wall = paced[i - i % 3 + 2 < paced.size() ? i - i % 3 + 2 : i].wall;
  auto from_lock = [](const Ticks& r) {
    std::vector<std::uint64_t> v;
    for (std::uint64_t s : r.applied) {
      if (s != 0 || !v.empty()) v.push_back(s);
    }
    v.resize(400);
    return v;
  };
  const auto a = from_lock(Simulate(TickPhase::kInput, paced, 6));
  EXPECT_EQ(a.front(), 1u);
  for (size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], k + 1) << "tick " << k << " applies input " << k + 1;
  EXPECT_EQ(from_lock(Simulate(TickPhase::kInput, jittered, 6)), a);
  EXPECT_EQ(from_lock(Simulate(TickPhase::kInput, bunched, 6)), a);
  // The fixed grid applies what came last: bunched inputs are skipped.
  EXPECT_NE(from_lock(Simulate(TickPhase::kFixed, bunched, 6)), a);
}

TEST(TickPacerTest, A72HzOr120HzClientDoesNotChangeTheWorldsRate) {
  for (double hz : {72.0, 120.0}) {
    SCOPED_TRACE(hz);
    const Ticks r = Simulate(TickPhase::kInput, Stream(0.25, 1 / hz, 20, 0.001), 20.25);
    EXPECT_NEAR(static_cast<double>(r.start.size()) / 20.25, 90, 0.5) << "ticks per second";
    // Every tick applies the newest input of its slot or before: never one older than a period.
    EXPECT_LE(Quantile(r.wait, 0.5), 0.4e-3 + 1e-9);
    EXPECT_EQ(r.late, 0u);
  }
}

TEST(TickPacerTest, AClockThatDriftsIsFollowed) {
  // 500 ppm fast and slow: a minute later, inputs still start their ticks as they arrive.
  for (double rate : {1.0005, 0.9995}) {
    SCOPED_TRACE(rate);
    std::vector<Arrival> in = Stream(0.2, kPeriod / rate, 60, 0.001, 50, rate);
    const Ticks r = Simulate(TickPhase::kInput, in, 60.2);
    std::vector<double> last(r.wait.end() - 900, r.wait.end());
    EXPECT_LE(Quantile(last, 1.0), 0.4e-3 + 1e-9);
    EXPECT_EQ(r.late, 0u);
  }
}

TEST(TickPacerTest, AClientWhoseClockRacesCannotRunTheWorldFast) {
  // Inputs every 2 ms, their clock at ten times the wall clock's rate, for 30 s.
  const Ticks r = Simulate(TickPhase::kInput, Stream(0.1, 0.002, 30, 0, 0, 10), 30.1);
  const double ahead = static_cast<double>(r.start.size()) * kPeriod - 30.1;
  // The grid at most 0.1 s and 0.1 % ahead, a tick at most a period before its place on it,
  // and the one started last.
  EXPECT_LE(ahead, 0.1 + 1e-3 * 30.1 + 2 * kPeriod) << "at most 0.1 s and 0.1 % ahead of the wall clock";
  EXPECT_GT(ahead, 0.05) << "it did run ahead as far as it may (the test would not see a looser limit)";
  // And one whose clock jumps a minute ahead now and then locks anew, without running ahead.
  std::vector<Arrival> jumps = Stream(0.1, kPeriod, 10);
  for (size_t i = 300; i < jumps.size(); ++i) jumps[i].t += 60;
  const Ticks j = Simulate(TickPhase::kInput, jumps, 10.1);
  EXPECT_LE(static_cast<double>(j.start.size()) * kPeriod, 10.1 + kPeriod);
  std::vector<double> after(j.wait.begin() + 400, j.wait.end());
  EXPECT_LE(Quantile(after, 1.0), 0.4e-3 + 1e-9);
}

TEST(TickPacerTest, AStalledClientLetsTheWorldGoOnAndLocksAgainWhenItComesBack) {
  std::vector<Arrival> in = Stream(0.2, kPeriod, 3);
  const std::vector<Arrival> back = Stream(4.2 + 0.4 * kPeriod, kPeriod, 3, 0, 1234.5 + 1.0);
  in.insert(in.end(), back.begin(), back.end());
  const Ticks r = Simulate(TickPhase::kInput, in, 7.2);
  EXPECT_NEAR(static_cast<double>(r.start.size()) / 7.2, 90, 1) << "the world went on while the client was away";
  EXPECT_GE(r.late, 1u);
  EXPECT_LE(r.late, 3u) << "three late ticks and the pacer lets go";
  // Between 3.3 s and 4.1 s the ticks ran at the wall clock's period.
  std::vector<double> gaps;
  for (size_t k = 1; k < r.start.size(); ++k) {
    if (r.start[k] > 3.3 && r.start[k] < 4.1) gaps.push_back(r.start[k] - r.start[k - 1]);
  }
  ASSERT_FALSE(gaps.empty());
  EXPECT_NEAR(Quantile(gaps, 0.5), kPeriod, 1e-9);
  std::vector<double> after(r.wait.end() - 200, r.wait.end());
  EXPECT_LE(Quantile(after, 1.0), 0.4e-3 + 1e-9) << "locked again to the client's new phase";
}

TEST(TickPacerTest, ATickIsDueWhenItsInputCameOrAtItsDeadline) {
  TickPacer pacer(kPeriod, TickPhase::kInput, 0.0);
  // Nothing locked: on the wall clock's grid.
  EXPECT_DOUBLE_EQ(pacer.DueTime(3), 3 * kPeriod);
  ClientMessage m;
  m.seq = 1;
  m.input.time = 50.0;
  pacer.Arrive(0.0, 0, m);  // locks: slot 0 starts now
  ASSERT_NE(pacer.Start(0, 0.0), nullptr);
  // Tick 1: due when its input comes (after the earliest it may start), not at that earliest.
  m.seq = 2;
  m.input.time = 50.0 + kPeriod;
  pacer.Arrive(0.9 * kPeriod, 1, m);
  EXPECT_DOUBLE_EQ(pacer.StartTime(1), 0.0);  // N_1 − period
  EXPECT_DOUBLE_EQ(pacer.DueTime(1), 0.9 * kPeriod);
  ASSERT_NE(pacer.Start(1, 0.9 * kPeriod), nullptr);
  // Tick 2 without an input: due at its deadline, N_2 + grace.
  EXPECT_NEAR(pacer.DueTime(2), pacer.StartTime(2), 1e-12);
  EXPECT_GT(pacer.DueTime(2), 2 * kPeriod);
}

}  // namespace
}  // namespace deimos::server::internal
