// Pick-and-places found in an episode's events and frames.
#include "deimos/record/pick_and_place.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "deimos/record/export_util.h"

namespace deimos::record {

using nlohmann::json;
using internal::ToPose;
using internal::ToTransform;

constexpr double kLiftHeight = 0.01;  // m above where it was grasped: lifted

std::vector<PickAndPlace> FindPickAndPlaces(const EpisodeInfo& info, const std::vector<EventRecord>& events,
                                            const std::vector<Frame>& frames) {
  std::vector<PickAndPlace> out;
  std::map<std::string, std::string> support;  // object -> the surface holding it now
  std::map<std::string, size_t> open;          // object -> its pick-and-place under way
  std::map<std::string, size_t> closed;        // object -> its last pick-and-place, released
  auto arm_of = [&](const std::string& gripper) {
    for (size_t a = 0; a < info.arms.size(); ++a) {
      if (info.arms[a] == gripper) return static_cast<int>(a);
    }
    return -1;
  };
  auto frame_at = [&](double t) {
    auto it = std::lower_bound(frames.begin(), frames.end(), t, [](const Frame& f, double v) { return f.t < v; });
    return static_cast<size_t>(std::min<std::ptrdiff_t>(it - frames.begin(), static_cast<std::ptrdiff_t>(frames.size()) - 1));
  };
  for (const EventRecord& e : events) {
    if (e.kind == "support_begin") {
      support[e.subject] = e.other;
      if (auto it = open.find(e.subject); it != open.end()) {
        out[it->second].set_down = e.t;
        out[it->second].to = e.other;
      } else if (auto c = closed.find(e.subject); c != closed.end() && out[c->second].set_down < 0 &&
                 e.t - out[c->second].release < 1.0) {
        out[c->second].set_down = e.t;  // let go just above the surface: it settles there
        out[c->second].to = e.other;
      }
    } else if (e.kind == "support_end") {
      if (auto it = open.find(e.subject); it != open.end() && out[it->second].lift_off < 0) {
        out[it->second].lift_off = e.t;
        if (out[it->second].from.empty()) out[it->second].from = e.other;
      }
      support.erase(e.subject);
    } else if (e.kind == "grasp_begin" && !e.subject.empty()) {
      PickAndPlace p;
      p.object = e.subject;
      p.gripper = e.other;
      p.grasp = e.t;
      const json j = json::parse(e.json, nullptr, false);
      const json held = j.is_object() && j.contains("object_in_palm") ? j["object_in_palm"] : json();
      if (held.is_array() && held.size() == 7 && std::all_of(held.begin(), held.end(), [](const json& v) { return v.is_number(); })) {
        for (size_t k = 0; k < 7; ++k) p.object_in_palm[k] = held[k].get<double>();
        p.held_pose_known = true;
      }
      p.from = support.count(e.subject) ? support[e.subject] : "";
      // The gripper started closing where its closure last stopped rising before the grasp.
      const int arm = arm_of(e.other);
      p.grasp_start = e.t;
      if (arm >= 0 && !frames.empty()) {
        size_t k = frame_at(e.t);
        while (k > 0 && frames[k - 1].arms[arm].gripper < frames[k].arms[arm].gripper - 1e-9) --k;
        p.grasp_start = frames[k].t;
      }
      open[e.subject] = out.size();
      closed.erase(e.subject);
      out.push_back(p);
    } else if (e.kind == "grasp_end" && open.count(e.subject)) {
      PickAndPlace& p = out[open[e.subject]];
      p.release = e.t;
      p.release_end = e.t;
      const int arm = arm_of(p.gripper);
      if (arm >= 0 && !frames.empty()) {
        size_t k = frame_at(e.t);
        while (k + 1 < frames.size() && frames[k + 1].arms[arm].gripper < frames[k].arms[arm].gripper - 1e-9) ++k;
        p.release_end = frames[k].t;
      }
      if (p.set_down < 0 && support.count(p.object)) {  // released where it already stood
        p.to = support[p.object];
      }
      closed[e.subject] = open[e.subject];
      open.erase(e.subject);
    }
  }
  // Placing starts where the object's last descent before the release began (1 mm of slack).
  for (PickAndPlace& p : out) {
    const auto o = std::find(info.objects.begin(), info.objects.end(), p.object) - info.objects.begin();
    if (p.release < 0 || frames.empty() || o >= static_cast<std::ptrdiff_t>(info.objects.size())) continue;
    size_t k = frame_at(p.release), top = k;
    while (k > 0 && frames[k - 1].t >= p.grasp) {
      --k;
      if (frames[k].objects[o][2] > frames[top].objects[o][2]) top = k;
      if (frames[k].objects[o][2] < frames[top].objects[o][2] - 0.001) break;
    }
    p.place_start = frames[top].t;
  }
  // Where the robot stood and where the object was: the frames at those moments.
  for (PickAndPlace& p : out) {
    const auto o = static_cast<size_t>(std::find(info.objects.begin(), info.objects.end(), p.object) - info.objects.begin());
    if (frames.empty() || o >= info.objects.size()) continue;
    const Frame& at_grasp = frames[frame_at(p.grasp)];
    p.base_at_grasp = at_grasp.base;
    if (o < at_grasp.objects.size()) p.object_at_grasp = at_grasp.objects[o];
    // Lifted: 1 cm above where it was grasped (its support ends at the grasp itself: the world
    // counts a held object as supported by nothing).
    if (p.lift_off >= 0 && o < at_grasp.objects.size()) {
      const double end = p.release >= 0 ? p.release : frames.back().t;
      for (size_t k = frame_at(p.grasp); k < frames.size() && frames[k].t <= end; ++k) {
        if (o < frames[k].objects.size() && frames[k].objects[o][2] >= p.object_at_grasp[2] + kLiftHeight) {
          p.lift_off = frames[k].t;
          break;
        }
      }
    }
    const double released = p.release >= 0 ? p.release : frames.back().t;
    p.base_at_release = frames[frame_at(released)].base;
    const Frame& resting = frames[frame_at(std::max({p.set_down, p.release_end, released}))];
    if (o < resting.objects.size()) p.object_placed = resting.objects[o];
  }
  return out;
}

Frame PickAndPlaceView(const Frame& f) {
  Frame v;
  v.tick = f.tick;
  v.t = f.t;
  v.base = f.base;
  v.objects = f.objects;
  v.arms = f.arms;
  return v;
}

Pose7 RelativePose(const Pose7& frame, const Pose7& p) { return ToPose(ToTransform(frame).inverse() * ToTransform(p)); }

Result<std::vector<PickAndPlace>> ReadPickAndPlaces(EpisodeStore& store, const EpisodeInfo& info,
                                                    const std::vector<EventRecord>& events) {
  std::vector<Frame> frames;
  Status read = ForEachFrame(store, info.id, [&](const Frame& f) {
    frames.push_back(PickAndPlaceView(f));
    return Status{};
  });
  if (!read.ok()) return read.error();
  return FindPickAndPlaces(info, events, frames);
}

json PickAndPlaceJson(const PickAndPlace& p) {
  auto pose = [](const Pose7& x) { return json::array({x[0], x[1], x[2], x[3], x[4], x[5], x[6]}); };
  json j = {{"type", "pick_and_place"}, {"object", p.object}, {"gripper", p.gripper}, {"from", p.from}, {"to", p.to},
            {"grasp_start", p.grasp_start}, {"grasp", p.grasp}, {"lift_off", p.lift_off}, {"place_start", p.place_start},
            {"set_down", p.set_down}, {"release", p.release}, {"release_end", p.release_end},
            {"base_at_grasp", pose(p.base_at_grasp)}, {"base_at_release", pose(p.base_at_release)},
            {"object_at_grasp", pose(p.object_at_grasp)}, {"object_placed", pose(p.object_placed)},
            {"object_in_base_at_grasp", pose(RelativePose(p.base_at_grasp, p.object_at_grasp))},
            {"object_in_base_at_release", pose(RelativePose(p.base_at_release, p.object_placed))}};
  j["object_in_palm"] = p.held_pose_known ? pose(p.object_in_palm) : json();
  return j;
}

}  // namespace deimos::record
