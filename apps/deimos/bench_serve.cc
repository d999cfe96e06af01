// deimos bench serve: the server on loopback with plain WebSocket clients: how long an
// operator's input takes to come back in a state, the tick time with one operator and four
// spectators, and the bytes each client receives per second.
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <mutex>
#include <thread>

#include "bench_clients.h"
#include "bench_common.h"
#include "deimos/embody/profile.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/server/http_server.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

// One mode's figures.
struct ServeRun {
  double seconds = 0;
  std::uint64_t inputs = 0;
  std::vector<double> latency_ms, tick_ms;
  double kbs_spectator = 0, kbs_operator = 0;
  std::uint64_t input_ticks = 0, late_ticks = 0;
};

// The project's PR2 in its kitchen served with `phase`: one operator at 90 Hz, four spectators.
Result<ServeRun> RunServe(server::TickPhase phase, double seconds) {
  const fs::path data = DataDir();
  Diagnostics d;
  auto session = session::Session::Load(data / "robots/pr2/pr2.urdf", data / "profiles/pr2.json",
                                       data / "worlds/kitchen/kitchen.json", {}, d);
  if (!session.ok()) return session.error();
  server::ServerOptions server_options;
  server_options.port = 0;
  server_options.tick_phase = phase;
  auto server = server::Server::Create(std::move(session).value(), server_options, d);
  if (!server.ok()) return server.error();
  (*server)->Start();
  const unsigned short port = (*server)->port();
  std::atomic<bool> running{true};
  // Four spectators, reading everything.
  constexpr int kSpectators = 4;
  std::vector<std::uint64_t> spectator_bytes(kSpectators, 0);
  std::vector<std::thread> spectators;
  for (int i = 0; i < kSpectators; ++i) spectators.push_back(Spectate(port, "/ws?role=spectator", running, spectator_bytes[i]));
  // The operator; the counters are read while it still sends (after it, the ticks go on without
  // input: late ones).
  std::uint64_t input_ticks = 0, late_ticks = 0;
  OperatorRun op = DriveOperator(port, "/ws?role=operator", seconds, [&] {
    input_ticks = (*server)->stats().input_ticks.load();
    late_ticks = (*server)->stats().late_ticks.load();
  });
  const double elapsed = op.seconds;
  running = false;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  (*server)->Stop();
  for (auto& t : spectators) t.join();
  ServeRun run;
  run.seconds = elapsed;
  run.inputs = op.inputs;
  run.latency_ms = std::move(op.latency_ms);
  run.tick_ms = (*server)->TickTimes();
  std::uint64_t spectator_total = 0;
  for (auto b : spectator_bytes) spectator_total += b;
  run.kbs_spectator = spectator_total / static_cast<double>(kSpectators) / elapsed / 1000;
  run.kbs_operator = op.bytes / elapsed / 1000;
  run.input_ticks = input_ticks;
  run.late_ticks = late_ticks;
  return run;
}

}  // namespace

int BenchServe(const BenchArgs& args, const fs::path&) {
  const double seconds = args.seconds > 0 ? args.seconds : 20;
  // Today's fixed phase and input as it arrives, one after the other on the same machine.
  const std::pair<const char*, server::TickPhase> modes[] = {{"fixed", server::TickPhase::kFixed},
                                                            {"input", server::TickPhase::kInput}};
  std::map<std::string, ServeRun> runs;
  for (const auto& [name, phase] : modes) {
    auto run = RunServe(phase, seconds);
    if (!run.ok()) {
      std::cerr << "deimos bench serve: " << run.error().message << "\n";
      return 1;
    }
    runs[name] = std::move(run).value();
  }
  if (args.json) {
    for (const auto& [name, phase] : modes) {
      const ServeRun& r = runs[name];
      Json j = {{"area", "serve"},
                {"tick_phase", name},
                {"seconds", r.seconds},
                {"inputs", r.inputs},
                {"inputs_applied", r.latency_ms.size()},
                {"latency_p50_ms", Quantile(r.latency_ms, 0.5)},
                {"latency_p99_ms", Quantile(r.latency_ms, 0.99)},
                {"tick_p50_ms", Quantile(r.tick_ms, 0.5)},
                {"tick_p99_ms", Quantile(r.tick_ms, 0.99)},
                {"input_ticks", r.input_ticks},
                {"late_ticks", r.late_ticks},
                {"spectators", 4},
                {"kB_per_s_per_spectator", r.kbs_spectator},
                {"kB_per_s_operator", r.kbs_operator}};
      std::cout << j.dump() << "\n";
    }
    return 0;
  }
  std::cout << std::fixed << std::setprecision(2)
            << "deimos bench serve: the project's PR2 in its kitchen on loopback, one operator sending at 90 Hz and "
               "4 spectators, "
            << std::setprecision(0) << seconds << " s per mode\n"
            << "(the 2020 reference streamed nothing to browsers: its client was the Unreal engine itself; no figures to compare)\n\n"
            << std::setprecision(2) << std::left << std::setw(34) << "" << std::setw(26) << "fixed phase (issue 7)"
            << "input as it arrives   goal\n";
  auto row = [&](const std::string& what, const std::string& fixed, const std::string& input, const std::string& goal) {
    std::cout << std::setw(34) << what << std::setw(26) << fixed << std::setw(22) << input << goal << "\n";
  };
  auto ms = [](double v) {
    std::ostringstream o;
    o << std::fixed << std::setprecision(2) << v << " ms";
    return o.str();
  };
  const ServeRun &f = runs["fixed"], &in = runs["input"];
  row("input to state p50", ms(Quantile(f.latency_ms, 0.5)), ms(Quantile(in.latency_ms, 0.5)), "");
  row("input to state p99", ms(Quantile(f.latency_ms, 0.99)), ms(Quantile(in.latency_ms, 0.99)), "<= 3 ms");
  row("inputs applied", std::to_string(f.latency_ms.size()) + " of " + std::to_string(f.inputs),
      std::to_string(in.latency_ms.size()) + " of " + std::to_string(in.inputs), "");
  row("ticks started by their input", "-", std::to_string(in.input_ticks) + ", " + std::to_string(in.late_ticks) + " late", "");
  row("tick (map + world + state) p50", ms(Quantile(f.tick_ms, 0.5)), ms(Quantile(in.tick_ms, 0.5)), "");
  row("tick p99", ms(Quantile(f.tick_ms, 0.99)), ms(Quantile(in.tick_ms, 0.99)), "");
  auto kbs = [](double v) {
    std::ostringstream o;
    o << std::fixed << std::setprecision(1) << v << " kB/s";
    return o.str();
  };
  row("state stream per spectator", kbs(f.kbs_spectator), kbs(in.kbs_spectator), "");
  row("to the operator", kbs(f.kbs_operator), kbs(in.kbs_operator), "");
  return 0;
}

}  // namespace deimos::app
