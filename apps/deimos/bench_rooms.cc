// deimos bench rooms: how many rooms at 90 Hz one `deimos serve` holds on this machine with
// every room meeting its tick deadline: rooms added a step at a time, each with a scripted
// operator sending at 90 Hz and a spectator, on the server's worker threads.
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench_clients.h"
#include "bench_common.h"
#include "deimos/server/http_server.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

constexpr double kDeadlineShare = 0.999;  // of a room's ticks done before the next is due

struct RoomRun {
  std::uint64_t ticks = 0, missed = 0, late = 0;
  OperatorRun op;
  std::uint64_t spectator_bytes = 0;
};

struct Step {
  int rooms = 0, threads = 0;
  double seconds = 0;
  std::vector<RoomRun> runs;
  double worst_share() const {  // the lowest share of ticks on time of any room
    double worst = 1;
    for (const RoomRun& r : runs) worst = std::min(worst, r.ticks ? 1.0 - static_cast<double>(r.missed) / r.ticks : 0.0);
    return worst;
  }
  bool meets() const { return worst_share() >= kDeadlineShare; }
};

nlohmann::json SessionOf(unsigned short port, const std::string& room) {
  auto [status, body] = HttpRequest(port, "/api/session?room=" + room);
  return status == 200 ? nlohmann::json::parse(body, nullptr, false) : nlohmann::json();
}

// `rooms` rooms of the project's PR2 in its kitchen (the main one and more made through the
// API), one operator and one spectator each, for `seconds`.
Result<Step> RunRooms(int rooms, double seconds) {
  const fs::path data = DataDir();
  Diagnostics d;
  auto catalog = session::Catalog::Load({{data / "robots/pr2/pr2.urdf", data / "profiles/pr2.json"}},
                                        {data / "worlds/kitchen/kitchen.json"}, {}, d);
  if (!catalog.ok()) return catalog.error();
  auto made = (*catalog)->Create("", "", "");
  if (!made.ok()) return made.error();
  server::ServerOptions options;
  options.port = 0;
  options.catalog = *catalog;
  options.max_rooms = rooms;
  auto server = server::Server::Create(std::move(made->session), options, d);
  if (!server.ok()) return server.error();
  (*server)->Start();
  const unsigned short port = (*server)->port();
  std::vector<std::string> ids = {"main"}, tokens = {""};
  for (int i = 1; i < rooms; ++i) {
    const std::string body = "{}";
    auto [status, reply] = HttpRequest(port, "/api/rooms", &body);
    if (status != 201) return Error{ErrorCode::kUnavailable, "POST /api/rooms: " + reply};
    const nlohmann::json j = nlohmann::json::parse(reply);
    ids.push_back(j["room"]["id"]);
    tokens.push_back(j["token"]);
  }
  Step step;
  step.rooms = rooms;
  step.threads = nlohmann::json::parse(HttpRequest(port, "/api/rooms").second)["tick_threads"];
  step.runs.resize(static_cast<size_t>(rooms));
  std::atomic<bool> running{true};
  std::vector<std::thread> spectators, operators;
  for (int i = 0; i < rooms; ++i) {
    spectators.push_back(Spectate(port, "/ws?room=" + ids[i], running, step.runs[i].spectator_bytes));
  }
  for (int i = 0; i < rooms; ++i) {
    operators.emplace_back([&, i] {
      RoomRun& r = step.runs[i];
      const nlohmann::json before = SessionOf(port, ids[i]);
      const std::string target = "/ws?room=" + ids[i] + "&role=operator" + (tokens[i].empty() ? "" : "&token=" + tokens[i]);
      // People join at their own moments: the operators' 90 Hz are spread over a period, not
      // all in step (which no two browsers are).
      std::this_thread::sleep_for(std::chrono::microseconds(11111 * i / rooms));
      r.op = DriveOperator(port, target, seconds, [&] {
        const nlohmann::json after = SessionOf(port, ids[i]);
        if (before.is_null() || after.is_null()) return;
        r.ticks = after["ticks"].get<std::uint64_t>() - before["ticks"].get<std::uint64_t>();
        r.missed = after["missed_ticks"].get<std::uint64_t>() - before["missed_ticks"].get<std::uint64_t>();
        r.late = after["late_ticks"].get<std::uint64_t>() - before["late_ticks"].get<std::uint64_t>();
      });
    });
  }
  for (auto& t : operators) t.join();
  running = false;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  (*server)->Stop();
  for (auto& t : spectators) t.join();
  step.seconds = seconds;
  return step;
}

nlohmann::json JsonOf(const Step& s) {
  std::vector<double> latency;
  std::uint64_t missed = 0, late = 0, min_ticks = ~0ull, bytes = 0, op_bytes = 0;
  nlohmann::json missed_per_room = nlohmann::json::array();
  for (const RoomRun& r : s.runs) {
    latency.insert(latency.end(), r.op.latency_ms.begin(), r.op.latency_ms.end());
    missed += r.missed;
    late += r.late;
    min_ticks = std::min(min_ticks, r.ticks);
    bytes += r.spectator_bytes;
    op_bytes += r.op.bytes;
    missed_per_room.push_back(r.missed);
  }
  const double kbs_spectator = bytes / static_cast<double>(s.rooms) / s.seconds / 1000;
  return {{"area", "rooms"},
          {"rooms", s.rooms},
          {"tick_threads", s.threads},
          {"seconds", s.seconds},
          {"ticks_per_room_min", min_ticks},
          {"missed_ticks", missed},
          {"missed_ticks_per_room", missed_per_room},
          {"on_time_share_worst_room", s.worst_share()},
          {"meets_deadline", s.meets()},
          {"late_ticks", late},
          {"latency_p50_ms", Quantile(latency, 0.5)},
          {"latency_p99_ms", Quantile(latency, 0.99)},
          {"kB_per_s_per_spectator", kbs_spectator},
          {"kB_per_s_total", (bytes + op_bytes) / s.seconds / 1000}};
}

}  // namespace

int BenchRooms(const BenchArgs& args, const fs::path&) {
  const double seconds = args.seconds > 0 ? args.seconds : 10;
  const int most = args.rooms > 0 ? args.rooms : 10;
  std::vector<int> counts;
  for (int n : {1, 2, 4, 6, 8, 10, 12, 16}) {
    if (n <= most) counts.push_back(n);
  }
  if (counts.empty() || counts.back() != most) counts.push_back(most);
  if (!args.json) {
    std::cout << "deimos bench rooms: rooms of the project's PR2 in its kitchen in one server, each with a scripted operator "
                 "at 90 Hz and a spectator, "
              << seconds << " s per step; a room meets its deadline when " << kDeadlineShare * 100
              << " % of its ticks are done before the next is due\n"
              << "(the 2020 reference ran one person on one PC with Unreal Engine: one room; goal here: at least 6)\n\n"
              << std::left << std::setw(7) << "rooms" << std::setw(9) << "threads" << std::setw(24) << "missed ticks per room"
              << std::setw(14) << "worst on time" << std::setw(22) << "input→state p50/p99" << std::setw(16) << "per spectator"
              << "all states out\n";
  }
  int best = 0;
  for (int n : counts) {
    auto step = RunRooms(n, seconds);
    if (!step.ok()) {
      std::cerr << "deimos bench rooms: " << step.error().message << "\n";
      return 1;
    }
    const nlohmann::json j = JsonOf(*step);
    if (step->meets()) best = std::max(best, n);
    if (args.json) {
      std::cout << j.dump() << "\n";
      continue;
    }
    std::string missed;
    for (const auto& m : j["missed_ticks_per_room"]) missed += (missed.empty() ? "" : " ") + std::to_string(m.get<std::uint64_t>());
    if (missed.size() > 22) missed = missed.substr(0, 19) + "...";
    std::ostringstream latency, spectator, total, share;
    latency << std::fixed << std::setprecision(2) << j["latency_p50_ms"].get<double>() << " / " << j["latency_p99_ms"].get<double>() << " ms";
    spectator << std::fixed << std::setprecision(1) << j["kB_per_s_per_spectator"].get<double>() << " kB/s";
    total << std::fixed << std::setprecision(2) << j["kB_per_s_total"].get<double>() / 1000 << " MB/s";
    share << std::fixed << std::setprecision(2) << j["on_time_share_worst_room"].get<double>() * 100 << " %" << (step->meets() ? "" : " ✗");
    std::cout << std::setw(7) << n << std::setw(9) << step->threads << std::setw(24) << missed << std::setw(14) << share.str()
              << std::setw(22) << latency.str() << std::setw(16) << spectator.str() << total.str() << "\n" << std::flush;
  }
  if (args.json) {
    std::cout << nlohmann::json{{"area", "rooms"}, {"summary", true}, {"most_rooms_meeting_deadline", best}, {"goal", 6}}.dump() << "\n";
  } else {
    std::cout << "\nrooms held with every room on time: " << best << " (goal: at least 6)\n";
  }
  return 0;
}

}  // namespace deimos::app
