#include "deimos/record/store.h"

#include "deimos/record/codec.h"


#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <map>
#include <optional>
#include <set>

namespace deimos::record {


// --- The checks every back end gets. ---------------------------------------------------------

Result<std::int64_t> EpisodeStore::BeginEpisode(const EpisodeInfo& info) {
  if (info.robot.empty() || info.world.empty()) return InvalidInput("episode: the robot and the world need names");
  for (const auto* names : {&info.dofs, &info.objects, &info.links}) {
    if (std::set<std::string>(names->begin(), names->end()).size() != names->size()) {
      return InvalidInput("episode: a name is given twice");
    }
  }
  auto id = DoBegin(info);
  if (id.ok()) shapes_.push_back({*id, {info.dofs.size(), info.objects.size(), info.furniture_dofs.size(), info.arms.size()}});
  return id;
}

Status EpisodeStore::Append(std::int64_t episode, std::span<const Frame> frames, std::span<const EventRecord> events) {
  auto shape = std::find_if(shapes_.begin(), shapes_.end(), [&](const auto& s) { return s.first == episode; });
  if (shape == shapes_.end()) return InvalidInput("episode " + std::to_string(episode) + ": not being recorded here");
  for (const Frame& f : frames) {
    const Shape& s = shape->second;
    if (f.q.size() != s.q || f.objects.size() != s.objects || f.furniture_q.size() != s.furniture || f.arms.size() != s.arms) {
      return InvalidInput("episode " + std::to_string(episode) + ", tick " + std::to_string(f.tick) +
                          ": the frame does not match the episode's DOFs, objects or arms");
    }
    for (double v : f.q) {
      if (!std::isfinite(v)) return InvalidInput("episode " + std::to_string(episode) + ", tick " + std::to_string(f.tick) + ": q is not finite");
    }
  }
  return DoAppend(episode, frames, events);
}

Status EpisodeStore::EndEpisode(std::int64_t episode, double ended, const std::string& outcome, const std::string& score) {
  if (!outcome.empty() && outcome != "success" && outcome != "unfinished") {
    return InvalidInput("outcome: '" + outcome + "' is not one (success, unfinished, or none)");
  }
  if (!score.empty()) {
    const nlohmann::json j = nlohmann::json::parse(score, nullptr, false);
    if (!j.is_object()) return InvalidInput("score: expected a JSON object");
  }
  return DoEnd(episode, ended, outcome, score);
}

Status EpisodeStore::Resume(std::int64_t episode) {
  auto info = Get(episode);
  if (!info.ok()) return info.error();
  if (std::none_of(shapes_.begin(), shapes_.end(), [&](const auto& s) { return s.first == episode; })) {
    shapes_.push_back({episode, {info->dofs.size(), info->objects.size(), info->furniture_dofs.size(), info->arms.size()}});
  }
  return {};
}
Result<std::vector<EpisodeInfo>> EpisodeStore::List() { return DoList(); }

Result<EpisodeInfo> EpisodeStore::Get(std::int64_t episode) {
  auto all = DoList();
  if (!all.ok()) return all.error();
  for (EpisodeInfo& i : *all) {
    if (i.id != episode) continue;
    // Frames() checks each frame against this shape: a caller that read the episode first
    // (the replay API, the exporters) does not make it list the episodes again.
    read_shapes_.insert_or_assign(episode, Shape{i.dofs.size(), i.objects.size(), i.furniture_dofs.size(), i.arms.size()});
    return std::move(i);
  }
  return NotFound(Where() + ": no episode " + std::to_string(episode));
}

Result<std::vector<Frame>> EpisodeStore::Frames(std::int64_t episode, std::int64_t first, std::int64_t last,
                                                 std::int64_t limit) {
  if (limit <= 0) return InvalidInput("frames: the limit must be positive");
  auto frames = DoFrames(episode, first, last, limit);
  if (!frames.ok() || frames->empty()) return frames;
  // Rows are untrusted: every frame must have the shape its episode says (a blob resized by
  // hand or by another program is an error, not a frame read with the wrong joints).
  auto shape = read_shapes_.find(episode);
  if (shape == read_shapes_.end()) {
    auto info = Get(episode);
    if (!info.ok()) return info.error();
    shape = read_shapes_.emplace(episode, Shape{info->dofs.size(), info->objects.size(), info->furniture_dofs.size(), info->arms.size()})
                .first;
  }
  const Shape& want = shape->second;
  for (const Frame& f : *frames) {
    auto check = [&](const char* column, size_t got, size_t expected) -> Status {
      if (got == expected) return {};
      return InvalidInput(Where() + ": episode " + std::to_string(episode) + ", tick " + std::to_string(f.tick) + ": " +
                          column + ": " + std::to_string(got) + " entries where the episode has " + std::to_string(expected));
    };
    for (Status s : {check("q", f.q.size(), want.q), check("objects", f.objects.size(), want.objects),
                     check("furniture_q", f.furniture_q.size(), want.furniture), check("arms", f.arms.size(), want.arms)}) {
      if (!s.ok()) return s.error();
    }
  }
  return frames;
}

Status ForEachFrame(EpisodeStore& store, std::int64_t episode, const std::function<Status(const Frame&)>& f,
                    const std::function<void(std::int64_t)>& progress) {
  constexpr std::int64_t kChunk = 1000;
  std::int64_t done = 0;
  for (std::int64_t next = INT64_MIN;;) {  // keyset paging: after the last tick read
    auto frames = store.Frames(episode, next, INT64_MAX, kChunk);
    if (!frames.ok()) return frames.error();
    if (frames->empty()) return {};
    for (const Frame& fr : *frames) {
      if (Status s = f(fr); !s.ok()) return s;
    }
    done += static_cast<std::int64_t>(frames->size());
    if (progress) progress(done);
    if (frames->back().tick == INT64_MAX) return {};
    next = frames->back().tick + 1;
  }
}
Result<std::vector<EventRecord>> EpisodeStore::Events(std::int64_t episode) { return DoEvents(episode); }
Status EpisodeStore::Delete(std::int64_t episode) {
  read_shapes_.erase(episode);
  return DoDelete(episode);
}


Result<std::int64_t> AppendEpisode(EpisodeStore& from, std::int64_t from_episode, EpisodeStore& to, std::int64_t to_episode,
                                   const std::function<void(std::int64_t)>& progress) {
  auto events = from.Events(from_episode);
  if (!events.ok()) return events.error();
  std::vector<Frame> batch;
  std::int64_t copied = 0;
  bool events_sent = false;
  auto flush = [&]() -> Status {
    const std::vector<EventRecord> none;
    if (Status s = to.Append(to_episode, batch, events_sent ? none : *events); !s.ok()) return s;
    events_sent = true;
    copied += static_cast<std::int64_t>(batch.size());
    batch.clear();
    if (progress) progress(copied);
    return {};
  };
  Status s = ForEachFrame(from, from_episode, [&](const Frame& f) -> Status {
    batch.push_back(f);
    return batch.size() == 1000 ? flush() : Status{};
  });
  if (s.ok() && (!batch.empty() || !events_sent)) s = flush();
  if (!s.ok()) return s.error();
  return copied;
}

bool IsDatabaseUrl(const std::string& where) {
  return where.rfind("postgresql://", 0) == 0 || where.rfind("postgres://", 0) == 0;
}

Result<std::unique_ptr<EpisodeStore>> OpenStore(const std::string& where) {
  if (IsDatabaseUrl(where)) return OpenPostgresStore(where);
  return OpenSqliteStore(where);
}

}  // namespace deimos::record
