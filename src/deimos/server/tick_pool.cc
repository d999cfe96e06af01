#include "deimos/server/tick_pool.h"

#include <algorithm>

namespace deimos::server::internal {

TickPool::TickPool(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Work(); });
}

TickPool::~TickPool() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  changed_.notify_all();
  for (std::thread& t : threads_) t.join();
}

TickPool::Entry* TickPool::Find(std::uint64_t id) {
  auto it = std::find_if(entries_.begin(), entries_.end(), [id](const Entry& e) { return e.id == id; });
  return it == entries_.end() ? nullptr : &*it;
}

std::uint64_t TickPool::Add(Step step) {
  std::uint64_t id;
  {
    std::lock_guard lock(mu_);
    id = next_id_++;
    entries_.push_back({id, std::move(step), Clock::now()});
  }
  changed_.notify_all();
  return id;
}

void TickPool::Wake(std::uint64_t id) {
  {
    std::lock_guard lock(mu_);
    Entry* e = Find(id);
    if (!e) return;
    if (e->running) {
      e->woken = true;
    } else {
      e->due = Clock::now();
    }
  }
  changed_.notify_all();
}

void TickPool::Remove(std::uint64_t id) {
  std::unique_lock lock(mu_);
  changed_.wait(lock, [&] {
    const Entry* e = Find(id);
    return !e || !e->running;
  });
  std::erase_if(entries_, [id](const Entry& e) { return e.id == id; });
  lock.unlock();
  changed_.notify_all();
}

void TickPool::Work() {
  std::unique_lock lock(mu_);
  while (!stopping_) {
    // The room due earliest that no thread is stepping.
    Entry* next = nullptr;
    for (Entry& e : entries_) {
      if (!e.running && (!next || e.due < next->due)) next = &e;
    }
    if (!next) {
      changed_.wait(lock);
      continue;
    }
    const Clock::time_point now = Clock::now();
    if (next->due > now) {
      changed_.wait_until(lock, next->due);
      continue;  // what is due earliest may have changed meanwhile
    }
    next->running = true;
    next->woken = false;
    const std::uint64_t id = next->id;
    Step step = next->step;  // entries_ may grow (and move) while it runs
    lock.unlock();
    const Clock::time_point due = step();
    lock.lock();
    if (Entry* e = Find(id)) {
      e->running = false;
      e->due = e->woken ? Clock::now() : due;
    }
    changed_.notify_all();
  }
}

}  // namespace deimos::server::internal
