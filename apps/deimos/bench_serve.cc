// deimos bench serve: the server on loopback with plain WebSocket clients: how long an
// operator's input takes to come back in a state, the tick time with one operator and four
// spectators, and the bytes each client receives per second.
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include "bench_common.h"
#include "deimos/embody/profile.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/server/http_server.h"

namespace deimos::app {

namespace fs = std::filesystem;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

struct Client {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  Client(unsigned short port, const std::string& target) {
    tcp::resolver resolver(ioc);
    net::connect(beast::get_lowest_layer(ws), resolver.resolve("127.0.0.1", std::to_string(port)));
    ws.handshake("localhost", target);
  }
};

}  // namespace

int BenchServe(const BenchArgs& args, const fs::path&) {
  const fs::path data = DataDir();
  const double seconds = args.seconds > 0 ? args.seconds : 20;
  Diagnostics d;
  auto session = session::Session::Load(data / "robots/pr2/pr2.urdf", data / "profiles/pr2.json",
                                       data / "worlds/kitchen/kitchen.json", {}, d);
  if (!session.ok()) {
    std::cerr << "deimos bench serve: " << session.error().message << "\n";
    return 1;
  }
  server::ServerOptions server_options;
  server_options.port = 0;
  auto server = server::Server::Create(std::move(session).value(), server_options, d);
  if (!server.ok()) {
    std::cerr << "deimos bench serve: " << server.error().message << "\n";
    return 1;
  }
  (*server)->Start();
  const unsigned short port = (*server)->port();
  std::atomic<bool> running{true};
  // Four spectators, reading everything.
  constexpr int kSpectators = 4;
  std::vector<std::uint64_t> spectator_bytes(kSpectators, 0);
  std::vector<std::thread> spectators;
  for (int i = 0; i < kSpectators; ++i) {
    spectators.emplace_back([&, i] {
      Client c(port, "/ws?role=spectator");
      beast::flat_buffer buffer;
      while (running) {
        beast::error_code read_error;
        c.ws.read(buffer, read_error);
        if (read_error) break;  // the server stopped
        spectator_bytes[i] += buffer.size();
        buffer.consume(buffer.size());
      }
      beast::error_code ec;
      c.ws.close(websocket::close_code::normal, ec);
    });
  }
  // The operator: an input every 11 ms (the hand moving), its seq timed until a state applies it.
  Client op(port, "/ws?role=operator");
  std::map<std::uint64_t, BenchClock::time_point> sent;
  std::vector<double> latency_ms;
  std::uint64_t operator_bytes = 0;
  // One thread writes and reads (a Beast stream takes no concurrent synchronous calls): send an
  // input every 11.1 ms, read whatever states have come in between.
  auto read_available = [&] {
    beast::flat_buffer buffer;
    while (beast::get_lowest_layer(op.ws).available() > 0) {
      beast::error_code ec;
      op.ws.read(buffer, ec);
      if (ec) return;
      const auto now = BenchClock::now();
      operator_bytes += buffer.size();
      const std::string text = beast::buffers_to_string(buffer.data());
      buffer.consume(buffer.size());
      const size_t at = text.find("\"input_seq\":");
      if (at == std::string::npos) continue;
      const std::uint64_t applied = std::stoull(text.substr(at + 12));
      for (auto it = sent.begin(); it != sent.end() && it->first <= applied;) {  // this one and any skipped
        if (it->first == applied) latency_ms.push_back(std::chrono::duration<double, std::milli>(now - it->second).count());
        it = sent.erase(it);
      }
    }
  };
  const auto start = BenchClock::now();
  std::uint64_t seq = 0;
  auto next_input = start;
  while (Seconds(BenchClock::now() - start) < seconds) {
    if (BenchClock::now() >= next_input) {
      ++seq;
      const double t = Seconds(BenchClock::now() - start);
      const double y = -0.25 + 0.1 * std::sin(t);
      char input[512];
      std::snprintf(input, sizeof input,
                    "{\"type\":\"input\",\"seq\":%llu,\"t\":%.4f,\"head\":{\"p\":[0,0,1.64],\"q\":[0,0,0,1]},"
                    "\"hands\":[null,{\"p\":[0.6,%.4f,1.0],\"q\":[0,0,0,1],\"trigger\":0}]}",
                    static_cast<unsigned long long>(seq), t, y);
      sent[seq] = BenchClock::now();
      op.ws.text(true);
      op.ws.write(net::buffer(std::string(input)));
      next_input += std::chrono::microseconds(11111);
    }
    read_available();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  const double elapsed = Seconds(BenchClock::now() - start);
  running = false;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  (*server)->Stop();
  for (auto& t : spectators) t.join();
  const std::vector<double> ticks = (*server)->TickTimes();
  std::uint64_t spectator_total = 0;
  for (auto b : spectator_bytes) spectator_total += b;
  const double per_client_kbs = spectator_total / static_cast<double>(kSpectators) / elapsed / 1000;
  if (args.json) {
    Json j = {{"area", "serve"},
              {"seconds", elapsed},
              {"inputs", seq},
              {"inputs_applied", latency_ms.size()},
              {"latency_p50_ms", Quantile(latency_ms, 0.5)},
              {"latency_p99_ms", Quantile(latency_ms, 0.99)},
              {"tick_p50_ms", Quantile(ticks, 0.5)},
              {"tick_p99_ms", Quantile(ticks, 0.99)},
              {"spectators", kSpectators},
              {"kB_per_s_per_spectator", per_client_kbs},
              {"kB_per_s_operator", operator_bytes / elapsed / 1000}};
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << std::fixed << std::setprecision(2)
            << "deimos bench serve: the project's PR2 in its kitchen on loopback, one operator sending at 90 Hz and "
            << kSpectators << " spectators, " << std::setprecision(0) << elapsed << " s\n"
            << "(the 2020 reference streamed nothing to browsers: its client was the Unreal engine itself; no figures to compare)\n\n"
            << std::setprecision(2)
            << "input to state latency   p50 " << Quantile(latency_ms, 0.5) << " ms   p99 " << Quantile(latency_ms, 0.99)
            << " ms   (" << latency_ms.size() << " of " << seq << " inputs applied; the loop takes the latest each 11.1 ms tick)\n"
            << "tick (map + world + state) p50 " << Quantile(ticks, 0.5) << " ms   p99 " << Quantile(ticks, 0.99) << " ms   ("
            << ticks.size() << " ticks)\n"
            << "state stream             " << per_client_kbs << " kB/s per spectator, " << operator_bytes / elapsed / 1000
            << " kB/s to the operator\n";
  return 0;
}

}  // namespace deimos::app
