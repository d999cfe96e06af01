// The JSON-lines export: the episode, its events, its frames, its pick-and-places.
#include <nlohmann/json.hpp>
#include <ostream>

#include "deimos/record/export_util.h"

namespace deimos::record {

namespace {

using nlohmann::json;

json PoseJson(const Pose7& p) { return json::array({p[0], p[1], p[2], p[3], p[4], p[5], p[6]}); }

}  // namespace

Status ExportJsonLines(EpisodeStore& store, std::int64_t episode, std::ostream& out, const ExportOptions& options) {
  auto e = store.Get(episode);
  if (!e.ok()) return e.error();
  const json meta = {{"type", "episode"}, {"id", e->id},         {"task", e->task},         {"robot", e->robot},
                     {"world", e->world}, {"world_hash", e->world_hash}, {"rate", e->rate},     {"started", e->started},   {"complete", e->complete},
                     {"dofs", e->dofs},   {"objects", e->objects}, {"arms", e->arms},       {"furniture_dofs", e->furniture_dofs},
                     {"links", e->links}, {"outcome", e->outcome.empty() ? json() : json(e->outcome)},
                     {"score", e->score.empty() ? json() : json::parse(e->score, nullptr, false)}};
  out << meta.dump() << "\n";
  auto events = store.Events(episode);
  if (!events.ok()) return events.error();
  for (const EventRecord& ev : *events) {
    const json j = {{"type", "event"}, {"t", ev.t}, {"kind", ev.kind}, {"subject", ev.subject}, {"other", ev.other}, {"value", ev.value}};
    out << j.dump() << "\n";
  }
  std::vector<Frame> slim;  // for the pick-and-places at the end
  Status written = internal::EachFrame(store, *e, options, [&](const Frame& f) {
    slim.push_back(PickAndPlaceView(f));
    json objects = json::object();
    for (size_t o = 0; o < f.objects.size() && o < e->objects.size(); ++o) objects[e->objects[o]] = PoseJson(f.objects[o]);
    json arms = json::object();
    for (size_t a = 0; a < f.arms.size() && a < e->arms.size(); ++a) {
      const ArmFrame& arm = f.arms[a];
      const bool holds = arm.holding >= 0 && arm.holding < static_cast<int>(e->objects.size());
      arms[e->arms[a]] = {{"attached", arm.attached}, {"error", arm.error},   {"target", PoseJson(arm.target)},
                          {"gripper", arm.gripper},   {"holding", holds ? json(e->objects[arm.holding]) : json()}};
    }
    json j = {{"type", "frame"},   {"tick", f.tick},       {"t", f.t},       {"base", PoseJson(f.base)},
              {"q", f.q},          {"objects", objects},   {"furniture_q", f.furniture_q},
              {"arms", arms},      {"input", f.input}};
    if (options.link_poses) {
      const std::vector<Pose7> poses = options.link_poses(f);
      json links = json::object();
      for (size_t l = 0; l < poses.size() && l < e->links.size(); ++l) links[e->links[l]] = PoseJson(poses[l]);
      j["links"] = std::move(links);
    }
    out << j.dump() << "\n";
    if (!out) return Status(Error{ErrorCode::kIo, "JSON lines: cannot write"});
    return Status{};
  });
  if (!written.ok()) return written;
  for (const PickAndPlace& p : FindPickAndPlaces(*e, *events, slim)) out << PickAndPlaceJson(p).dump() << "\n";
  if (!out) return Error{ErrorCode::kIo, "JSON lines: cannot write"};
  return {};
}

}  // namespace deimos::record
