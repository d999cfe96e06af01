#pragma once
/// @file
/// The WebSocket clients `deimos bench serve` and `deimos bench rooms` drive a server with: a
/// scripted operator sending at 90 Hz and timing each input until a state applies it, and a
/// spectator reading every state. Plain Beast clients on loopback, `TCP_NODELAY` as a
/// browser's WebSocket.

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <poll.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "bench_common.h"
#include "deimos/server/http_client.h"

namespace deimos::app {

struct WsClient {
  boost::asio::io_context ioc;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws{ioc};
  WsClient(unsigned short port, const std::string& target) {
    boost::asio::ip::tcp::resolver resolver(ioc);
    boost::asio::connect(boost::beast::get_lowest_layer(ws), resolver.resolve("127.0.0.1", std::to_string(port)));
    boost::beast::get_lowest_layer(ws).set_option(boost::asio::ip::tcp::no_delay(true));
    ws.handshake("localhost", target);
  }
  void Close() {
    boost::beast::error_code ec;
    ws.close(boost::beast::websocket::close_code::normal, ec);
  }
};

/// What a scripted operator measured.
struct OperatorRun {
  std::uint64_t inputs = 0, bytes = 0;
  std::vector<double> latency_ms;  ///< per input a state applied, from its send
  double seconds = 0;
};

/// Drives `target` (a /ws?role=operator URL) for `seconds`: an input every 11.1 ms (the right
/// hand moving slowly, so the arm's IK works every tick), reading whatever states came in
/// between. One thread writes and reads (a Beast stream takes no concurrent synchronous calls).
/// `sending` is called once the inputs stop, before the connection closes (read the server's
/// counters there).
template <class Sending>
OperatorRun DriveOperator(unsigned short port, const std::string& target, double seconds, Sending sending) {
  namespace beast = boost::beast;
  WsClient op(port, target);
  OperatorRun run;
  std::map<std::uint64_t, BenchClock::time_point> sent;
  auto read_available = [&] {
    beast::flat_buffer buffer;
    while (beast::get_lowest_layer(op.ws).available() > 0) {
      beast::error_code ec;
      op.ws.read(buffer, ec);
      if (ec) return;
      const auto now = BenchClock::now();
      run.bytes += buffer.size();
      const std::string text = beast::buffers_to_string(buffer.data());
      buffer.consume(buffer.size());
      const size_t at = text.find("\"input_seq\":");
      if (at == std::string::npos) continue;
      const std::uint64_t applied = std::stoull(text.substr(at + 12));
      for (auto it = sent.begin(); it != sent.end() && it->first <= applied;) {  // this one and any skipped
        if (it->first == applied) run.latency_ms.push_back(std::chrono::duration<double, std::milli>(now - it->second).count());
        it = sent.erase(it);
      }
    }
  };
  const auto start = BenchClock::now();
  auto next_input = start;
  while (Seconds(BenchClock::now() - start) < seconds) {
    if (BenchClock::now() >= next_input) {
      ++run.inputs;
      const double t = Seconds(BenchClock::now() - start);
      const double y = -0.25 + 0.1 * std::sin(t);
      char input[512];
      std::snprintf(input, sizeof input,
                    "{\"type\":\"input\",\"seq\":%llu,\"t\":%.4f,\"head\":{\"p\":[0,0,1.64],\"q\":[0,0,0,1]},"
                    "\"hands\":[null,{\"p\":[0.6,%.4f,1.0],\"q\":[0,0,0,1],\"trigger\":0}]}",
                    static_cast<unsigned long long>(run.inputs), t, y);
      sent[run.inputs] = BenchClock::now();
      op.ws.text(true);
      op.ws.write(boost::asio::buffer(std::string(input)));
      next_input += std::chrono::microseconds(11111);
    }
    read_available();
    // Sleep until a state comes or the next input is due (not a busy poll: the clients share
    // the machine with the server they measure).
    pollfd fd{beast::get_lowest_layer(op.ws).native_handle(), POLLIN, 0};
    const auto wait = std::max(BenchClock::duration::zero(), next_input - BenchClock::now());
    const timespec timeout{0, static_cast<long>(std::chrono::duration_cast<std::chrono::nanoseconds>(wait).count())};
    ppoll(&fd, 1, &timeout, nullptr);
  }
  run.seconds = Seconds(BenchClock::now() - start);
  sending();
  op.Close();
  return run;
}

/// A spectator of `target` (a /ws URL) reading every message into `bytes` until `running` goes
/// false (and one more message comes) or the server closes.
inline std::thread Spectate(unsigned short port, const std::string& target, const std::atomic<bool>& running, std::uint64_t& bytes) {
  return std::thread([port, target, &running, &bytes] {
    WsClient c(port, target);
    boost::beast::flat_buffer buffer;
    while (running) {
      boost::beast::error_code read_error;
      c.ws.read(buffer, read_error);
      if (read_error) break;  // the server stopped
      bytes += buffer.size();
      buffer.consume(buffer.size());
    }
    c.Close();
  });
}

/// One HTTP request to the server on loopback (a body makes it a JSON POST): status and body.
inline std::pair<int, std::string> HttpRequest(unsigned short port, const std::string& target, const std::string* body = nullptr) {
  server::HttpReply r = server::LoopbackRequest(port, body ? boost::beast::http::verb::post : boost::beast::http::verb::get, target, body);
  return {r.status, std::move(r.body)};
}

}  // namespace deimos::app
