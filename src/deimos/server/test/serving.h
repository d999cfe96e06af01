#pragma once
// What the server module's tests share: a server made from a session, failing the test on any
// warning its assets give (the project's own models must load clean); blocking HTTP and
// WebSocket clients (Beast) and an operator's input message.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "deimos/server/http_client.h"
#include "deimos/server/http_server.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::server::testing {

using session::testing::KitchenSession;
using session::testing::RecordScript;

inline Result<std::unique_ptr<Server>> CreateServer(std::unique_ptr<session::Session> session, ServerOptions options) {
  Diagnostics d;
  auto server = Server::Create(std::move(session), std::move(options), d);
  EXPECT_TRUE(d.empty()) << d.Format();
  return server;
}

// The project's PR2 and both of its kitchens, with their task cards.
inline std::shared_ptr<const session::Catalog> KitchenCatalog() {
  const std::filesystem::path src = deimos::testing::SourceDir();
  Diagnostics d;
  auto catalog = session::Catalog::Load({{src / "robots/pr2/pr2.urdf", src / "profiles/pr2.json"}},
                                        {src / "worlds/kitchen/kitchen.json", src / "worlds/kitchen/kitchen_rearranged.json"}, {}, d);
  EXPECT_TRUE(catalog.ok()) << catalog.error().message;
  EXPECT_TRUE(d.empty()) << d.Format();
  return catalog.ok() ? *catalog : nullptr;
}

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

using Http = HttpReply;

// One HTTP/1.1 request on a connection of its own; a body makes it a JSON POST.
inline Http Request(unsigned short port, http::verb verb, const std::string& target, const std::string* body = nullptr) {
  return LoopbackRequest(port, verb, target, body);
}

inline Http Get(unsigned short port, const std::string& target) { return Request(port, http::verb::get, target); }

inline Http Post(unsigned short port, const std::string& target, const std::string& body) {
  return Request(port, http::verb::post, target, &body);
}

// A blocking WebSocket client.
class Client {
 public:
  Client(unsigned short port, const std::string& target) : ws_(ioc_) {
    tcp::resolver resolver(ioc_);
    net::connect(beast::get_lowest_layer(ws_), resolver.resolve("127.0.0.1", std::to_string(port)));
    ws_.handshake("localhost", target);
  }
  void Send(const std::string& text) {
    ws_.text(true);
    ws_.write(net::buffer(text));
  }
  json Read() {
    beast::flat_buffer buffer;
    ws_.read(buffer);
    return json::parse(beast::buffers_to_string(buffer.data()));
  }
  // Reads until a message of `type` comes.
  json ReadType(const std::string& type) {
    for (int i = 0; i < 10000; ++i) {
      json j = Read();
      if (j["type"] == type) return j;
    }
    return {};
  }
  void Close() { ws_.close(websocket::close_code::normal); }

 private:
  net::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
};

// An operator's input: standing at the stage origin, the right hand at p_S (stage frame, z up).
inline std::string Input(std::uint64_t seq, const Eigen::Vector3d& p_S, double trigger = 0) {
  json hand = {{"p", {p_S.x(), p_S.y(), p_S.z()}}, {"q", {0, 0, 0, 1}}, {"trigger", trigger}};
  return json{{"type", "input"}, {"seq", seq}, {"t", seq / 90.0},
              {"head", {{"p", {0, 0, 1.64}}, {"q", {0, 0, 0, 1}}}},
              {"hands", {nullptr, hand}}}.dump();
}

// An operator's input message from a scripted operator's input (the stage frame, z up), at `t`.
inline std::string InputMessage(std::uint64_t seq, double t, const embody::OperatorInput& in) {
  auto pose = [](const RigidTransform& X) {
    const Eigen::Quaterniond q(X.linear());
    return json{{"p", {X.translation().x(), X.translation().y(), X.translation().z()}}, {"q", {q.x(), q.y(), q.z(), q.w()}}};
  };
  json hands = json::array();
  for (const embody::ControllerInput& c : in.hands) {
    if (!c.connected) {
      hands.push_back(nullptr);
      continue;
    }
    json h = pose(c.X_SG);
    h["trigger"] = c.trigger;
    h["grip"] = c.grip;
    h["stick"] = {c.thumbstick.x(), c.thumbstick.y()};
    h["a"] = c.button_a;
    h["b"] = c.button_b;
    h["stick_press"] = c.thumbstick_press;
    hands.push_back(h);
  }
  json m = {{"type", "input"}, {"seq", seq}, {"t", t}, {"hands", hands}, {"reset_arms", in.reset_arms}, {"calibrate", in.calibrate}};
  m["head"] = in.headset_connected ? pose(in.X_SH) : json(nullptr);
  return m.dump();
}

// Reads states until the one that applied input `seq`, then `more`.
inline json StateAfter(Client& c, std::uint64_t seq, int more = 5) {
  json state;
  for (int i = 0; i < 2000; ++i) {
    state = c.ReadType("state");
    if (state["input_seq"] == seq) break;
  }
  for (int i = 0; i < more; ++i) state = c.ReadType("state");
  return state;
}

// Runs worlds/kitchen/scripts/SCRIPT.json over the operator's WebSocket until the state says the
// task is done or the script ends; returns the last state. Each input waits for the state that
// applied it: on a loaded machine the person is slower, never faster than the room's ticks (a
// backlog of inputs applied in one tick would squeeze a half-second grasp into a few ticks).
inline json DriveScript(Client& op, const std::string& script, const RigidTransform& X_WS, std::uint64_t& seq) {
  auto s = embody::LoadScript(deimos::testing::SourceDir() / ("worlds/kitchen/scripts/" + script + ".json"), X_WS);
  EXPECT_TRUE(s.ok()) << s.error().message;
  json state;
  if (!s.ok()) return state;
  const std::uint64_t first = seq;
  while (!s->op->done()) {
    ++seq;
    op.Send(InputMessage(seq, static_cast<double>(seq - first) / 90.0, s->op->Next()));
    do {
      state = op.ReadType("state");
    } while (state["input_seq"].is_number() && state["input_seq"].get<std::uint64_t>() < seq);
    if (state["task"].is_object() && state["task"]["done"] == true) break;
  }
  return state;
}

}  // namespace deimos::server::testing
