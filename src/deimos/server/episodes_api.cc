#include "deimos/server/episodes_api.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/record/export.h"
#include "deimos/record/leaderboard.h"
#include "deimos/record/store.h"
#include "deimos/server/protocol.h"

namespace deimos::server {

namespace fs = std::filesystem;

std::string Query(std::string_view target, std::string_view key) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return {};
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    const std::string_view item = rest.substr(0, amp);
    const size_t eq = item.find('=');
    if (item.substr(0, eq) == key) {
      // Percent-decoded ("%20", "+": a space); a broken escape stays as it is.
      const std::string_view v = eq == std::string_view::npos ? std::string_view() : item.substr(eq + 1);
      std::string out;
      for (size_t i = 0; i < v.size(); ++i) {
        const auto hex = [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; };
        if (v[i] == '%' && i + 2 < v.size() && hex(v[i + 1]) && hex(v[i + 2])) {
          out += static_cast<char>(std::stoi(std::string(v.substr(i + 1, 2)), nullptr, 16));
          i += 2;
        } else {
          out += v[i] == '+' ? ' ' : v[i];
        }
      }
      return out;
    }
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return {};
}

namespace {

ApiReply Reply(const std::string& db, const model::RobotModel& robot, const std::string& path, std::string_view target) {
  auto fail = [](int status, const std::string& m) { return ApiReply{status, ErrorJson(m)}; };
  if (db.empty()) return fail(404, "episodes: this server keeps none (--no-record)");
  if (!record::IsDatabaseUrl(db) && !fs::exists(db)) {
    if (path == "/api/leaderboard") return {200, record::LeaderboardJson({}, Query(target, "task"))};
    return {200, path == "/api/episodes" ? "[]" : ErrorJson("episodes: none recorded yet")};
  }
  auto store = record::OpenStore(db);
  if (!store.ok()) return fail(503, store.error().message);
  auto info_json = [](const record::EpisodeInfo& e) {
    return nlohmann::json{{"id", e.id}, {"task", e.task}, {"player", e.player}, {"outcome", e.outcome.empty() ? nlohmann::json() : nlohmann::json(e.outcome)},
                          {"score", e.score.empty() ? nlohmann::json() : nlohmann::json::parse(e.score, nullptr, false)},
                          {"robot", e.robot}, {"world", e.world}, {"rate", e.rate},
                          {"started", e.started}, {"ended", e.ended}, {"complete", e.complete}, {"frames", e.frames},
                          {"events", e.events}, {"dofs", e.dofs}, {"objects", e.objects}, {"arms", e.arms},
                          {"furniture_dofs", e.furniture_dofs}};
  };
  if (path == "/api/leaderboard") {
    const std::string task = Query(target, "task");
    if (task.empty()) return fail(400, "task: which task's leaderboard (?task=breakfast)");
    auto list = (*store)->List();
    if (!list.ok()) return fail(500, list.error().message);
    return {200, record::LeaderboardJson(record::Leaderboard(*list, task), task)};
  }
  if (path == "/api/episodes") {
    auto list = (*store)->List();
    if (!list.ok()) return fail(500, list.error().message);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& e : *list) out.push_back(info_json(e));
    return {200, out.dump()};
  }
  const std::string rest = path.substr(std::string("/api/episodes/").size());
  const size_t slash = rest.find('/');
  const std::string id_text = rest.substr(0, slash);
  const std::string what = slash == std::string::npos ? "" : rest.substr(slash + 1);
  char* end = nullptr;
  const long long id = std::strtoll(id_text.c_str(), &end, 10);
  if (id_text.empty() || *end != 0) return fail(400, "episode: expected a number, got \"" + id_text.substr(0, 40) + "\"");
  auto info = (*store)->Get(id);
  if (!info.ok()) return fail(info.error().code == ErrorCode::kNotFound ? 404 : 500, info.error().message);
  if (what.empty()) {
    auto events = (*store)->Events(id);
    if (!events.ok()) return fail(500, events.error().message);
    nlohmann::json j = info_json(*info);
    nlohmann::json ev = nlohmann::json::array();
    for (const auto& e : *events) ev.push_back({{"t", e.t}, {"kind", e.kind}, {"subject", e.subject}, {"other", e.other}, {"value", e.value}});
    j["event_list"] = std::move(ev);
    // Its pick-and-places, segmented from the events and frames, as `episodes show` gives them.
    auto found = record::ReadPickAndPlaces(**store, *info, *events);
    if (!found.ok()) return fail(500, found.error().message);
    nlohmann::json picks = nlohmann::json::array();
    for (const auto& p : *found) picks.push_back(record::PickAndPlaceJson(p));
    j["pick_and_places"] = std::move(picks);
    return {200, j.dump()};
  }
  if (what != "frames") return fail(404, "episode " + id_text + ": no \"" + what.substr(0, 40) + "\" (frames?)");
  auto number = [&](const char* key, long long fallback) {
    const std::string v(Query(target, key));
    return v.empty() ? fallback : std::strtoll(v.c_str(), nullptr, 10);
  };
  // Paged: at most `limit` frames (20,000 at the most) from tick `from`; the next page starts
  // after the last tick returned (ticks count from the server's start, not the episode's).
  const long long from = number("from", 0), to = number("to", INT64_MAX);
  const long long limit = std::clamp<long long>(number("limit", 5000), 1, 20000);
  auto frames = (*store)->Frames(id, from, to, limit);
  if (!frames.ok()) return fail(500, frames.error().message);
  // Columns, so that plots take them as they are.
  nlohmann::json tick = nlohmann::json::array(), t = nlohmann::json::array(), base = nlohmann::json::array(),
                 q = nlohmann::json::array(), objects = nlohmann::json::array(), furniture = nlohmann::json::array(),
                 arms = nlohmann::json::array();
  for (const auto& f : *frames) {
    tick.push_back(f.tick);
    t.push_back(f.t);
    base.push_back(f.base);
    q.push_back(f.q);
    objects.push_back(f.objects);
    furniture.push_back(f.furniture_q);
    nlohmann::json a = nlohmann::json::array();
    for (const auto& arm : f.arms) {
      a.push_back({{"attached", arm.attached}, {"error", arm.error}, {"target", arm.target}, {"gripper", arm.gripper},
                   {"holding", arm.holding}});
    }
    arms.push_back(std::move(a));
  }
  nlohmann::json j = {{"episode", id}, {"from", from}, {"limit", limit}, {"tick", tick}, {"t", t}, {"base", base}, {"q", q},
                      {"objects", objects}, {"furniture_q", furniture}, {"arms", arms}};
  if (Query(target, "links") == "1") {
    // Every link's world pose, by forward kinematics of the served robot (it must be the
    // episode's: the same DOFs and links).
    std::vector<std::string> names;
    for (const model::Link& l : robot.links()) names.push_back(l.name);
    if (names != info->links || static_cast<size_t>(robot.num_dofs()) != info->dofs.size()) {
      return fail(409, "links: episode " + id_text + " was recorded with another robot than this server serves");
    }
    kinematics::KinematicsData fk(robot);
    nlohmann::json links = nlohmann::json::array();
    for (const auto& f : *frames) {
      const auto& b = f.base;
      kinematics::ForwardKinematics(robot, fk, f.q, MakeTransform(Eigen::Vector3d(b[0], b[1], b[2]), b[3], b[4], b[5], b[6]));
      nlohmann::json poses = nlohmann::json::array();
      for (int l = 0; l < robot.num_links(); ++l) {
        const RigidTransform& X = fk.X_WL(l);
        const Eigen::Vector4d qv = QuaternionXyzw(X);
        poses.push_back({X.translation().x(), X.translation().y(), X.translation().z(), qv[0], qv[1], qv[2], qv[3]});
      }
      links.push_back(std::move(poses));
    }
    j["link_names"] = names;
    j["links"] = std::move(links);
  }
  return {200, j.dump()};
}

}  // namespace

ApiReply EpisodesReply(const std::string& db, const model::RobotModel& robot, const std::string& path, std::string_view target) {
  try {
    return Reply(db, robot, path, target);
  } catch (const nlohmann::json::exception& e) {  // a row that is not valid JSON text (bad UTF-8 that slipped through)
    return {500, ErrorJson(std::string("episodes: a stored value cannot be sent as JSON: ") + e.what())};
  } catch (const std::exception& e) {
    return {500, ErrorJson(std::string("episodes: ") + e.what())};
  }
}

}  // namespace deimos::server
