#pragma once
/// @file
/// The worker threads the rooms tick on (docs/protocol.md, "Rooms"): as many as the machine
/// has cores, shared by every room. A room is a step function that runs its tick when it is due
/// and says when it wants to be asked again; a thread always takes the room that is due
/// earliest, so a slow room holds one thread and the others go on on the rest. A room is never
/// stepped by two threads at once. Internal to the server module.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace deimos::server::internal {

class TickPool {
 public:
  using Clock = std::chrono::steady_clock;
  /// Runs what is due, then returns when it wants to run next.
  using Step = std::function<Clock::time_point()>;

  /// `threads` <= 0: one per core.
  explicit TickPool(int threads = 0);
  /// Joins the threads (every room must be removed first).
  ~TickPool();
  TickPool(const TickPool&) = delete;
  TickPool& operator=(const TickPool&) = delete;

  int threads() const { return static_cast<int>(threads_.size()); }

  /// A room from now on, stepped at once; returns its id.
  std::uint64_t Add(Step step);
  /// Asks room `id` to step now (an input came): if it is running, again when it is done.
  void Wake(std::uint64_t id);
  /// Room `id` is never stepped again; waits until a step of it that runs has returned. Never
  /// call it from the room's own step.
  void Remove(std::uint64_t id);

 private:
  struct Entry {
    std::uint64_t id;
    Step step;
    Clock::time_point due;
    bool running = false, woken = false;
  };
  void Work();
  Entry* Find(std::uint64_t id);

  std::mutex mu_;
  std::condition_variable changed_;  // a room was added, woken, done or removed; or stopping
  std::vector<Entry> entries_;
  std::uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace deimos::server::internal
