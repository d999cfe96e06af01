// `deimos serve` over a real socket: HTTP, the API, the WebSocket session with an operator and
// spectators, untrusted input, disconnects. The clients are plain Beast clients.
#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <csignal>
#include <thread>
#include <unistd.h>

#include "deimos/act/executor.h"
#include "deimos/common/testing.h"
#include "deimos/server/test/serving.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/server/http_server.h"
#include "deimos/record/store.h"
#include "deimos/server/protocol.h"
#include "deimos/session/recording.h"

#include <sqlite3.h>

namespace deimos::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
namespace fs = std::filesystem;

using testing::KitchenSession;

using testing::Client;
using testing::Get;
using testing::Http;
using testing::Input;
using testing::Post;
using testing::Request;
using testing::StateAfter;

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    web_ = deimos::testing::TempDir("web_root");
    std::ofstream(web_ / "index.html") << "<!doctype html><title>Deimos</title>";
    std::ofstream(web_.parent_path() / "secret.txt") << "not to be served";
    ServerOptions options;
    options.port = 0;
    options.web_root = web_;
    auto server = testing::CreateServer(KitchenSession(), options);
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(server).value();
    server_->Start();
    port_ = server_->port();
  }
  void TearDown() override {
    if (server_) server_->Stop();
  }
  fs::path web_;
  std::unique_ptr<Server> server_;
  unsigned short port_ = 0;
};

int Pr2Dofs() {
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  return (*model::LoadUrdfFile(deimos::testing::SourceDir() / "robots/pr2/pr2.urdf", options, d))->num_dofs();
}

TEST_F(ServerTest, ServesTheClientTheAssetsAndTheApi) {
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(Get(port_, "/").body, "<!doctype html><title>Deimos</title>");
  const Http glb = Get(port_, "/robot.glb");
  EXPECT_EQ(glb.status, 200);
  EXPECT_EQ(glb.body.substr(0, 4), "glTF");
  EXPECT_EQ(Get(port_, "/world.glb").body.substr(0, 4), "glTF");
  EXPECT_EQ(Get(port_, "/objects/cup.glb").body.substr(0, 4), "glTF");
  const json session = json::parse(Get(port_, "/api/session").body);
  EXPECT_EQ(session["protocol"], kProtocolVersion);
  EXPECT_EQ(session["rate"], 90);
  EXPECT_GT(session["ticks"].get<int>(), 0) << "the loop runs without anyone connected";
  const json robot = json::parse(Get(port_, "/api/robot").body);
  EXPECT_EQ(robot["name"], "pr2");
  EXPECT_EQ(robot["dofs"].size(), static_cast<size_t>(Pr2Dofs()));
  // Static files never leave their folder.
  EXPECT_EQ(Get(port_, "/../secret.txt").status, 400);
  EXPECT_EQ(Get(port_, "/%2e%2e/secret.txt").status, 404);
  EXPECT_EQ(Get(port_, "/nothing.js").status, 404);
}

TEST_F(ServerTest, TheOperatorDrivesTheArmAndASpectatorSeesTheSameState) {
  Client op(port_, "/ws?role=operator");
  const json welcome = op.ReadType("welcome");
  EXPECT_EQ(welcome["protocol"], kProtocolVersion);
  EXPECT_EQ(welcome["role"], "operator");
  EXPECT_EQ(welcome["robot"]["arms"][0]["name"], "right");
  Client spectator(port_, "/ws?role=spectator");
  EXPECT_EQ(spectator.ReadType("welcome")["role"], "spectator");
  // The right hand 55 cm ahead, 25 cm to the right, 1 m high: reachable for the PR2.
  const Eigen::Vector3d hand(0.55, -0.25, 1.0);
  for (std::uint64_t seq = 1; seq <= 150; ++seq) {
    op.Send(Input(seq, hand));
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
  }
  const json state = StateAfter(op, 150);
  EXPECT_EQ(state["operator"], true);
  EXPECT_EQ(state["input_seq"], 150);
  const json& right = state["arms"][0];
  EXPECT_EQ(right["attached"], true);
  EXPECT_LT(right["error"].get<double>(), 0.01) << "the palm within 1 cm of the hand's target";
  // The target is the hand in the world: the stage starts at the robot's start (0.4, 0, 0).
  EXPECT_NEAR(right["target"][0].get<double>(), 0.95, 1e-3);
  EXPECT_NEAR(right["target"][1].get<double>(), -0.25, 1e-3);
  // The spectator gets the same states.
  const json seen = spectator.ReadType("state");
  EXPECT_EQ(seen["q"].size(), static_cast<size_t>(Pr2Dofs()));
  EXPECT_EQ(seen["objects"].size(), 3u);
  EXPECT_EQ(json::parse(Get(port_, "/api/session").body)["spectators"], 1);
  // A spectator cannot drive.
  spectator.Send(Input(1, hand));
  EXPECT_EQ(spectator.ReadType("error")["message"], "type: a spectator cannot drive the robot");
}

TEST_F(ServerTest, ASecondOperatorIsToldSo) {
  Client op(port_, "/ws?role=operator");
  op.ReadType("welcome");
  Client second(port_, "/ws?role=operator");
  const json answer = second.Read();
  EXPECT_EQ(answer["type"], "error");
  EXPECT_NE(answer["message"].get<std::string>().find("an operator is already connected"), std::string::npos);
}

// A deployment's limits: the spectator token watches but cannot drive, the operator's drives;
// beyond --max-spectators a spectator is told the room is full and a place frees when one leaves.
TEST(ServerLimitsTest, ASpectatorTokenOnlyWatchesAndAFullRoomSaysSo) {
  ServerOptions options;
  options.port = 0;
  options.token = "drive-secret";
  options.spectator_token = "watch";
  options.max_spectators = 2;
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  (*server)->Start();
  const unsigned short port = (*server)->port();
  auto first = std::make_unique<Client>(port, "/ws?role=spectator&token=watch");
  EXPECT_EQ(first->ReadType("welcome")["role"], "spectator");
  Client second(port, "/ws?role=spectator&token=drive-secret");  // the operator's token watches too
  EXPECT_EQ(second.ReadType("welcome")["role"], "spectator");
  {
    Client third(port, "/ws?role=spectator&token=watch");
    const json answer = third.Read();
    EXPECT_EQ(answer["type"], "error");
    EXPECT_NE(answer["message"].get<std::string>().find("the room is full (2 spectators"), std::string::npos) << answer;
    EXPECT_ANY_THROW(third.Read()) << "and the connection is closed";
  }
  // The watch token cannot drive: the upgrade is refused; nor switch recording.
  EXPECT_ANY_THROW(Client(port, "/ws?role=operator&token=watch"));
  EXPECT_ANY_THROW(Client(port, "/ws?role=spectator&token=wrong"));
  EXPECT_EQ(Get(port, "/api/session?token=watch").status, 200);
  EXPECT_EQ(Get(port, "/api/session?token=wrong").status, 403);
  EXPECT_EQ(Post(port, "/api/recording?token=watch", R"({"record": false})").status, 403);
  EXPECT_EQ(Post(port, "/api/recording?token=drive-secret", R"({"record": false})").status, 200);
  // The operator's token drives.
  Client op(port, "/ws?role=operator&token=drive-secret");
  EXPECT_EQ(op.ReadType("welcome")["role"], "operator");
  op.Send(Input(1, Eigen::Vector3d(0.55, -0.25, 1.0)));
  EXPECT_EQ(StateAfter(op, 1, 0)["input_seq"], 1);
  // A spectator leaves: its place is free again.
  first->Close();
  first.reset();
  for (int i = 0; i < 200 && (*server)->stats().spectators.load() > 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  Client again(port, "/ws?role=spectator&token=watch");
  EXPECT_EQ(again.ReadType("welcome")["role"], "spectator");
  (*server)->Stop();
  // A spectator token without the operator's would let anyone drive.
  ServerOptions bad;
  bad.port = 0;
  bad.spectator_token = "watch";
  Diagnostics d;
  auto refused = Server::Create(KitchenSession(), bad, d);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("--spectator-token needs --token"), std::string::npos) << refused.error().message;
}

TEST_F(ServerTest, AFloodOfMalformedMessagesLeavesTheSessionRunningAndTheRobotWhereItWas) {
  Client op(port_, "/ws?role=operator");
  op.ReadType("welcome");
  for (std::uint64_t seq = 1; seq <= 60; ++seq) {
    op.Send(Input(seq, Eigen::Vector3d(0.55, -0.25, 1.0)));
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
  }
  const json before = StateAfter(op, 60, 20);
  const std::vector<std::string> bad = {
      "not json", "[]", "{}", R"({"type": "fly"})", R"({"type": "input", "hands": [null]})",
      R"({"type": "input", "head": {"p": [0, 0, 1e400], "q": [0, 0, 0, 1]}})",
      R"({"type": "input", "head": {"p": [0, 0, "x"], "q": [0, 0, 0, 1]}})",
      R"({"type": "input", "head": {"p": [0, 0, 1], "q": [0, 0, 0, 0]}})",
      R"({"type": "input", "hands": [null, {"p": [0, 0, 1], "q": [0, 0, 0, 1], "trigger": 7}]})",
      std::string(20000, '{')};
  int sent = 0;
  for (int round = 0; round < 50; ++round) {
    for (const std::string& b : bad) {
      op.Send(b);
      ++sent;
    }
  }
  int errors = 0;
  std::string last;
  json after;
  while (errors < sent - 50) {  // the 20 kB ones close nothing; every one gets an answer
    json j = op.Read();
    if (j["type"] == "error") {
      ++errors;
      last = j["message"];
    }
    if (j["type"] == "state") after = j;
  }
  after = op.ReadType("state");
  EXPECT_GE(server_->stats().rejected.load(), 450u);
  // The robot stayed: the last good input still drives it, nothing else did.
  for (size_t i = 0; i < before["q"].size(); ++i) EXPECT_NEAR(after["q"][i].get<double>(), before["q"][i].get<double>(), 0.01) << i;
  EXPECT_GT(after["tick"].get<int>(), before["tick"].get<int>());
  // The errors name what is wrong.
  EXPECT_EQ(ParseClientMessage(R"({"type": "input", "hands": [null, {"p": [0, 0, 1], "q": [0, 0, 0, 1], "trigger": 7}]})")
                .error()
                .message,
            "hands[1].trigger: expected a number in 0 .. 1");
  EXPECT_EQ(ParseClientMessage("not json").error().message, "message: not valid JSON");
  EXPECT_EQ(ParseClientMessage(R"({"type": "input", "head": {"p": [0, 0, 1], "q": [0, 0, 0, 0]}})").error().message,
            "head.q: expected a unit quaternion");
}

TEST_F(ServerTest, TheOperatorLeavingFreezesTheRobotAndComingBackResumes) {
  auto op = std::make_unique<Client>(port_, "/ws?role=operator");
  op->ReadType("welcome");
  for (std::uint64_t seq = 1; seq <= 90; ++seq) {
    op->Send(Input(seq, Eigen::Vector3d(0.55, -0.25, 1.0)));
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
  }
  op->Close();
  op.reset();
  Client spectator(port_, "/ws?role=spectator");
  spectator.ReadType("welcome");
  json a = spectator.ReadType("state");
  for (int i = 0; i < 30; ++i) spectator.ReadType("state");
  json b = spectator.ReadType("state");
  EXPECT_EQ(b["operator"], false);
  for (size_t i = 0; i < a["q"].size(); ++i) EXPECT_EQ(a["q"][i], b["q"][i]) << "frozen, DOF " << i;
  // Back: the operator's new hand position moves the arm again.
  Client again(port_, "/ws?role=operator");
  EXPECT_EQ(again.ReadType("welcome")["role"], "operator");
  for (std::uint64_t seq = 1; seq <= 120; ++seq) {
    again.Send(Input(seq, Eigen::Vector3d(0.6, -0.1, 1.1)));
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
  }
  const json c = StateAfter(again, 120);
  EXPECT_EQ(c["operator"], true);
  EXPECT_NEAR(c["arms"][0]["target"][0].get<double>(), 1.0, 1e-3);
  EXPECT_LT(c["arms"][0]["error"].get<double>(), 0.01);
}

// HTTPS and WSS with a self-signed certificate and a token, beyond loopback.
TEST(TlsTest, SelfSignedHttpsAndWssWithAToken) {
  ServerOptions options;
  options.bind = "0.0.0.0";  // allowed: TLS and a token
  options.port = 0;
  options.tls_self_signed = true;
  options.token = "s3cret";
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  EXPECT_TRUE((*server)->tls());
  EXPECT_EQ((*server)->tls_fingerprint().size(), 32u * 3 - 1) << "SHA-256 as AA:BB:...";
  (*server)->Start();
  const unsigned short port = (*server)->port();
  net::io_context ioc;
  net::ssl::context ctx(net::ssl::context::tls_client);
  ctx.set_verify_mode(net::ssl::verify_none);  // self-signed: the user checks the fingerprint
  tcp::resolver resolver(ioc);
  auto https = [&](const std::string& target) {
    beast::ssl_stream<beast::tcp_stream> stream(ioc, ctx);
    beast::get_lowest_layer(stream).connect(resolver.resolve("127.0.0.1", std::to_string(port)));
    stream.handshake(net::ssl::stream_base::client);
    http::request<http::empty_body> req{http::verb::get, target, 11};
    req.set(http::field::host, "localhost");
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response<http::string_body> res;
    http::read(stream, buffer, res);
    return std::make_pair(static_cast<int>(res.result_int()), res.body());
  };
  EXPECT_EQ(https("/api/session?token=s3cret").first, 200);
  EXPECT_EQ(https("/api/session").first, 403);
  EXPECT_EQ(https("/robot.glb").second.substr(0, 4), "glTF");
  websocket::stream<beast::ssl_stream<tcp::socket>> ws(ioc, ctx);
  net::connect(beast::get_lowest_layer(ws), resolver.resolve("127.0.0.1", std::to_string(port)));
  ws.next_layer().handshake(net::ssl::stream_base::client);
  ws.handshake("localhost", "/ws?role=operator&token=s3cret");
  beast::flat_buffer buffer;
  ws.read(buffer);
  EXPECT_EQ(json::parse(beast::buffers_to_string(buffer.data()))["type"], "welcome");
  ws.close(websocket::close_code::normal);
  // A wrong token is refused at the upgrade.
  websocket::stream<beast::ssl_stream<tcp::socket>> bad(ioc, ctx);
  net::connect(beast::get_lowest_layer(bad), resolver.resolve("127.0.0.1", std::to_string(port)));
  bad.next_layer().handshake(net::ssl::stream_base::client);
  EXPECT_THROW(bad.handshake("localhost", "/ws?role=operator&token=wrong"), boost::system::system_error);
  (*server)->Stop();
}

TEST(TlsTest, ACertificateFileThatIsNotThereIsAClearError) {
  ServerOptions options;
  options.port = 0;
  options.tls_cert = "/nonexistent/cert.pem";
  options.tls_key = "/nonexistent/key.pem";
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.error().message.rfind("--tls-cert /nonexistent/cert.pem: ", 0), 0u) << server.error().message;
}

// Recording into a SQLite file and into a real PostgreSQL database: the same test.
class ServerRecordingTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::string Db(const std::string& name) { return deimos::testing::StoreFor(GetParam(), name); }
};

INSTANTIATE_TEST_SUITE_P(Backends, ServerRecordingTest, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

void Drive(Client& op, std::uint64_t& seq, int ticks) {
  for (int k = 0; k < ticks; ++k, ++seq) {
    op.Send(Input(seq, Eigen::Vector3d(0.55, -0.25, 1.0)));
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
  }
}

TEST_P(ServerRecordingTest, AnOperatorsSessionIsRecordedAsAnEpisode) {
  const std::string db = Db("server_record");
  ASSERT_FALSE(db.empty());
  ServerOptions options;
  options.port = 0;
  options.record_db = db;
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(server.ok());
  (*server)->Start();
  {
    Client op((*server)->port(), "/ws?role=operator");
    op.ReadType("welcome");
    std::uint64_t seq = 1;
    Drive(op, seq, 45);
    // Notes for the episode: from the operator, from a spectator (the experimenter), and the API.
    op.Send(R"({"type":"annotate","text":"the cup wobbled"})");
    Client spectator((*server)->port(), "/ws?role=spectator");
    spectator.ReadType("welcome");
    spectator.Send(R"({"type":"annotate","text":"good grasp"})");
    EXPECT_EQ(Post((*server)->port(), "/api/annotation", R"({"text": "from the API"})").status, 200);
    EXPECT_EQ(Post((*server)->port(), "/api/annotation", R"({"text": ""})").status, 400);
    Drive(op, seq, 45);
    const json state = StateAfter(op, seq - 1);
    EXPECT_EQ(state["recording"], 1) << "the state says it is recording";
    EXPECT_EQ(state["recording_state"], "recording");
    spectator.Close();
    op.Close();
  }
  for (int i = 0; i < 100 && (*server)->stats().episodes_recorded.load() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ((*server)->stats().episodes_recorded.load(), 1) << "the episode ended when the operator left";
  (*server)->Stop();
  auto store = record::OpenStore(db);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto list = (*store)->List();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_TRUE((*list)[0].complete);
  EXPECT_GE((*list)[0].frames, 80) << "about a second of driving";
  EXPECT_LE((*list)[0].frames, 200);
  std::set<std::string> notes;
  const std::vector<record::EventRecord> events = (*store)->Events(1).value();
  for (const auto& e : events) {
    if (e.kind == "annotation") notes.insert(e.subject);
  }
  EXPECT_EQ(notes, (std::set<std::string>{"the cup wobbled", "good grasp", "from the API"}));
  // The replay API serves it, link poses materialized by forward kinematics on request.
  auto replayer = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(replayer.ok());
  (*replayer)->Start();
  const unsigned short port = (*replayer)->port();
  const json listed = json::parse(Get(port, "/api/episodes").body);
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0]["frames"], (*list)[0].frames);
  const json one = json::parse(Get(port, "/api/episodes/1").body);
  EXPECT_EQ(one["event_list"].size(), static_cast<size_t>((*list)[0].events));
  EXPECT_EQ(one["pick_and_places"], json::array()) << "driving about, nothing picked up";
  const json frames = json::parse(Get(port, "/api/episodes/1/frames?from=0&to=20&links=1").body);
  const auto stored = (*store)->Frames(1, 0, 20).value();
  ASSERT_EQ(frames["tick"].size(), stored.size());
  ASSERT_FALSE(stored.empty());
  EXPECT_EQ(frames["q"][0].get<std::vector<double>>(), stored[0].q);
  ASSERT_EQ(frames["links"][0].size(), frames["link_names"].size());
  EXPECT_EQ(frames["link_names"][0], "base_footprint");
  const auto& root = frames["links"][0][0];  // the root link is the base
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(root[k].get<double>(), stored[0].base[k], 1e-12);
  // Paged by the last tick returned: every frame once, whatever tick the episode began at.
  std::vector<std::int64_t> ticks;
  for (std::int64_t from = 0;;) {
    const json page = json::parse(Get(port, "/api/episodes/1/frames?from=" + std::to_string(from) + "&limit=20").body);
    if (page["tick"].empty()) break;
    EXPECT_LE(page["tick"].size(), 20u);
    for (const auto& t : page["tick"]) ticks.push_back(t);
    from = ticks.back() + 1;
  }
  EXPECT_EQ(static_cast<std::int64_t>(ticks.size()), (*list)[0].frames);
  EXPECT_TRUE(std::is_sorted(ticks.begin(), ticks.end()));
  EXPECT_EQ(Get(port, "/api/episodes/7").status, 404);
  EXPECT_EQ(Get(port, "/api/episodes/abc/frames").status, 400);
  (*replayer)->Stop();
}

// The episode an operator's input stream makes, sent in groups of `bunch` inputs (1: one
// every 11 ms, as a client sends them; 4: four at once every 44 ms, as a congested network
// delivers them), its frames from the first input on.
std::vector<record::Frame> EpisodeOfStream(const std::string& db, TickPhase phase, int bunch, int inputs) {
  ServerOptions options;
  options.port = 0;
  options.record_db = db;
  options.tick_phase = phase;
  options.input_grace = 90;  // a second: this test's client may stall on a loaded machine
  auto server = testing::CreateServer(KitchenSession(), options);
  EXPECT_TRUE(server.ok());
  if (!server.ok()) return {};
  (*server)->Start();
  {
    Client op((*server)->port(), "/ws?role=operator");
    op.ReadType("welcome");
    for (int i = 1; i <= inputs; ++i) {
      // The hand sweeps: every input is another pose.
      op.Send(Input(static_cast<std::uint64_t>(i), Eigen::Vector3d(0.5 + 0.001 * i, -0.25, 1.0)));
      if (i % bunch == 0) std::this_thread::sleep_for(std::chrono::milliseconds(11 * bunch));
    }
    StateAfter(op, static_cast<std::uint64_t>(inputs), 1);
    op.Close();
  }
  for (int i = 0; i < 200 && (*server)->stats().episodes_recorded.load() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  (*server)->Stop();
  auto store = record::OpenStore(db);
  EXPECT_TRUE(store.ok());
  if (!store.ok()) return {};
  auto list = (*store)->List();
  EXPECT_EQ(list->size(), 1u);
  if (list->size() != 1) return {};
  return (*store)->Frames((*list)[0].id).value();
}

TEST(ServerInputTest, TheSameInputStreamPacedOrBunchedIsTheSameEpisode) {
  constexpr int kInputs = 90;
  const fs::path dir = deimos::testing::TempDir("server_input_stream");
  const auto paced = EpisodeOfStream((dir / "paced.db").string(), TickPhase::kInput, 1, kInputs);
  const auto bunched = EpisodeOfStream((dir / "bunched.db").string(), TickPhase::kInput, 4, kInputs);
  ASSERT_GE(paced.size(), static_cast<size_t>(kInputs));
  ASSERT_GE(bunched.size(), static_cast<size_t>(kInputs));
  for (int k = 0; k < kInputs; ++k) {
    SCOPED_TRACE(k);
    ASSERT_EQ(paced[k].input, bunched[k].input) << "tick " << k << " applied the same input";
    if (k > 0) {
      ASSERT_NE(paced[k].input, paced[k - 1].input) << "each tick its own input: none skipped";
    }
    ASSERT_EQ(paced[k].q.size(), bunched[k].q.size());
    for (size_t i = 0; i < paced[k].q.size(); ++i) ASSERT_NEAR(paced[k].q[i], bunched[k].q[i], 1e-9);
  }
}

// A collection week: two stations (two servers, two operators driving at the same time) record
// into one PostgreSQL database; the episodes do not collide, and the command line selects one
// station's task.
TEST(ServerStationsTest, TwoServersRecordIntoOnePostgresqlDatabaseAtOnce) {
  const std::string db = deimos::testing::StoreFor("postgresql", "server_stations");
  ASSERT_FALSE(db.empty()) << "the test script starts PostgreSQL (scripts/postgres start main)";
  std::vector<std::unique_ptr<Server>> stations;
  for (const char* task : {"set-table-a", "set-table-b"}) {
    ServerOptions options;
    options.port = 0;
    options.record_db = db;
    options.task = task;
    auto server = testing::CreateServer(KitchenSession(), options);
    ASSERT_TRUE(server.ok()) << server.error().message;
    (*server)->Start();
    stations.push_back(std::move(server).value());
  }
  // Both operators at once, each twice (two episodes per station, interleaved in the store).
  std::vector<std::thread> operators;
  for (auto& station : stations) {
    operators.emplace_back([port = station->port()] {
      for (int session = 0; session < 2; ++session) {
        Client op(port, "/ws?role=operator");
        op.ReadType("welcome");
        std::uint64_t seq = 1;
        Drive(op, seq, 60);
        StateAfter(op, seq - 1, 1);
        op.Close();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  for (auto& t : operators) t.join();
  for (auto& station : stations) {
    for (int i = 0; i < 200 && station->stats().episodes_recorded.load() < 2; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(station->stats().episodes_recorded.load(), 2);
    station->Stop();
  }
  auto store = record::OpenStore(db);
  ASSERT_TRUE(store.ok()) << store.error().message;
  const auto list = (*store)->List().value();
  ASSERT_EQ(list.size(), 4u);
  std::set<std::int64_t> ids;
  std::map<std::string, int> by_task;
  for (const auto& e : list) {
    ids.insert(e.id);
    ++by_task[e.task];
    EXPECT_TRUE(e.complete);
    EXPECT_GE(e.frames, 50);
  }
  EXPECT_EQ(ids.size(), 4u) << "no two episodes share an id";
  EXPECT_EQ(by_task, (std::map<std::string, int>{{"set-table-a", 2}, {"set-table-b", 2}}));
  const auto listed = deimos::testing::RunCommand(std::string(DEIMOS_BINARY) + " episodes --db '" + db +
                                                  "' list --task set-table-b --complete");
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_EQ(std::count(listed.out.begin(), listed.out.end(), '\n'), 3) << "a header and two episodes:\n" << listed.out;
  EXPECT_EQ(listed.out.find("set-table-a"), std::string::npos) << listed.out;
}

TEST_P(ServerRecordingTest, RecordingIsSwitchedOffAndOnByTheOperatorAndByTheApi) {
  const std::string db = Db("server_switch");
  ASSERT_FALSE(db.empty());
  ServerOptions options;
  options.port = 0;
  options.record_db = db;
  options.task = "warm-up";
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(server.ok());
  (*server)->Start();
  const unsigned short port = (*server)->port();
  {
    Client op(port, "/ws?role=operator");
    op.ReadType("welcome");
    std::uint64_t seq = 1;
    Drive(op, seq, 30);  // episode 1, "warm-up"
    op.Send(R"({"type":"recording","record":false})");
    Drive(op, seq, 30);  // not recorded
    const json paused = StateAfter(op, seq - 1);
    EXPECT_TRUE(paused["recording"].is_null());
    EXPECT_EQ(paused["recording_state"], "paused") << "the client's switch shows what the server does";
    op.Send(R"({"type":"annotate","text":"nobody records this"})");
    EXPECT_EQ(op.ReadType("error")["message"], "annotate: no episode is being recorded, the note is not kept");
    EXPECT_EQ(json::parse(Get(port, "/api/recording").body)["record"], false);
    op.Send(R"({"type":"recording","record":true,"task":"cup to island"})");
    Drive(op, seq, 30);  // episode 2
    EXPECT_EQ(StateAfter(op, seq - 1)["recording"], 2);
    // The API switches it too, and says what it refuses.
    const Http off = Post(port, "/api/recording", R"({"record": false})");
    EXPECT_EQ(off.status, 200) << off.body;
    EXPECT_EQ(json::parse(off.body)["record"], false);
    Drive(op, seq, 20);
    const json off_state = StateAfter(op, seq - 1);
    EXPECT_TRUE(off_state["recording"].is_null());
    EXPECT_EQ(off_state["recording_state"], "paused") << "switched off by the API: the client sees it";
    const Http bad = Post(port, "/api/recording", R"({"record": "yes"})");
    EXPECT_EQ(bad.status, 400);
    EXPECT_EQ(json::parse(bad.body)["message"], "record: expected true (start) or false (stop)");
    EXPECT_EQ(Post(port, "/api/recording", R"({"record": true, "task": "bowl to island"})").status, 200);
    Drive(op, seq, 30);  // episode 3
    op.Close();
  }
  for (int i = 0; i < 100 && (*server)->stats().episodes_recorded.load() < 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  (*server)->Stop();
  auto store = record::OpenStore(db);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto list = (*store)->List().value();
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].task, "warm-up");
  EXPECT_EQ(list[1].task, "cup to island");
  EXPECT_EQ(list[2].task, "bowl to island");
  for (const auto& e : list) {
    EXPECT_TRUE(e.complete);
    EXPECT_GE(e.frames, 20);
    EXPECT_LE(e.frames, 60);
  }
}

// `deimos serve` killed with kill -9 while an operator drives: the episode file opens, the
// episode is there, cut off, without gaps, up to at most a second before the last state seen.
// KillOnce: one recording server killed with SIGKILL after the operator has seen `ticks` states:
// the ticks it lost (the last tick the operator saw minus the last recorded frame's; 0 when the
// server recorded beyond it before the signal landed), or nullopt after a failure the test has
// reported.
std::optional<int> KillOnce(const fs::path& dir, int ticks) {
  const fs::path db = dir / "episodes.db", out = dir / "serve.txt";
  const auto started = deimos::testing::RunCommand(
      "(" + std::string(DEIMOS_BINARY) + " serve --port 0 --db " + db.string() + " > " + out.string() + " 2>&1 & echo $!)");
  const int pid = std::atoi(started.out.c_str());
  EXPECT_GT(pid, 0) << started.err;
  if (pid <= 0) return std::nullopt;
  // Its address, once it serves.
  unsigned short port = 0;
  for (int i = 0; i < 600 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream in(out);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("open http://localhost:");
    if (at != std::string::npos) port = static_cast<unsigned short>(std::atoi(text.c_str() + at + 22));
  }
  EXPECT_GT(port, 0) << "deimos serve did not start";
  if (port == 0) {
    ::kill(pid, SIGKILL);
    return std::nullopt;
  }
  std::int64_t last_tick = 0;
  {
    Client op(port, "/ws?role=operator");
    op.ReadType("welcome");
    std::uint64_t seq = 1;
    Drive(op, seq, ticks);
    last_tick = StateAfter(op, seq - 1, 0)["tick"].get<std::int64_t>();
    EXPECT_EQ(::kill(pid, SIGKILL), 0);
  }
  deimos::testing::RunCommand("while kill -0 " + std::to_string(pid) + " 2>/dev/null; do sleep 0.05; done");
  auto store = record::OpenSqliteStore(db);
  EXPECT_TRUE(store.ok()) << store.error().message << " (the file opens cleanly after the kill)";
  if (!store.ok()) return std::nullopt;
  auto list = (*store)->List();
  EXPECT_TRUE(list.ok()) << list.error().message;
  // Killed before the recorder's writer had opened the store (it does so on its own thread; a
  // loaded disk can take longer than an early kill): nothing was kept, every state the operator
  // saw since it came (and the recording began) is lost.
  if (list.ok() && list->empty()) return ticks;
  if (!list.ok() || list->size() != 1u) {
    ADD_FAILURE() << "expected one episode";
    return std::nullopt;
  }
  EXPECT_FALSE((*list)[0].complete) << "cut off, and marked so";
  auto frames = (*store)->Frames((*list)[0].id);
  EXPECT_TRUE(frames.ok());
  if (!frames.ok() || frames->empty()) {
    ADD_FAILURE() << "no frame was kept";
    return std::nullopt;
  }
  for (size_t i = 1; i < frames->size(); ++i) {
    if ((*frames)[i].tick != (*frames)[i - 1].tick + 1) {
      ADD_FAILURE() << "a gap after tick " << (*frames)[i - 1].tick;
      return std::nullopt;
    }
  }
  return static_cast<int>(std::max<std::int64_t>(0, last_tick - frames->back().tick));
}

// Ten kills at seeded random moments of an episode (0.5 to 4 s in): each loses at most a second
// of frames (90 ticks), judged by the server's own tick numbers; the worst is reported.
TEST(ServerCrashTest, KillingTheServerAtTenRandomMomentsLosesAtMostTheLastSecondEachTime) {
  std::mt19937 rng(20261215);
  std::uniform_int_distribution<int> moment(45, 360);
  int worst = 0;
  std::string report;
  for (int k = 0; k < 10; ++k) {
    const int ticks = moment(rng);
    const std::optional<int> kill = KillOnce(deimos::testing::TempDir("server_kill_" + std::to_string(k)), ticks);
    ASSERT_TRUE(kill) << "kill " << k;
    const int lost = *kill;
    EXPECT_LE(lost, 90) << "kill " << k << " after " << ticks << " states lost " << lost << " ticks";
    worst = std::max(worst, lost);
    report += " " + std::to_string(ticks) + ":" + std::to_string(lost);
  }
  std::printf("kills (states seen:ticks lost):%s; worst %d ticks (%.2f s)\n", report.c_str(), worst, worst / 90.0);
}

TEST(ServerOptionsTest, BindingBeyondLoopbackIsRefusedWithTheWayToAQuest) {
  ServerOptions options;
  options.bind = "0.0.0.0";
  options.port = 0;
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().message.find("adb reverse"), std::string::npos) << server.error().message;
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_TRUE(IsLoopback("::1"));
  EXPECT_TRUE(IsLoopback("localhost"));
  EXPECT_FALSE(IsLoopback("192.168.1.5"));
}

}  // namespace
}  // namespace deimos::server

// Store rows are untrusted: an episode whose task is not UTF-8 must give a 5xx naming it, and
// the server goes on (it used to terminate on a json type_error).
namespace deimos::server {
namespace {

// A SQLite file with `frames` frames of one episode of the project's PR2 in its kitchen.
fs::path EpisodeFile(const std::string& name, int frames) {
  const fs::path file = deimos::testing::TempDir(name) / "episodes.db";
  auto session = KitchenSession();
  auto store = record::OpenSqliteStore(file);
  EXPECT_TRUE(store.ok());
  if (!session || !store.ok()) return file;
  embody::OperatorInput still;
  session->Tick(still);
  auto id = (*store)->BeginEpisode(session::EpisodeInfoOf(*session, "cup to island", "test"));
  EXPECT_TRUE(id.ok());
  std::vector<record::Frame> batch;
  record::Frame f = session::FrameOf(*session, still);
  for (int t = 0; t < frames; ++t) {
    f.tick = t;
    f.t = t / 90.0;
    batch.push_back(f);
    if (batch.size() == 1000 || t + 1 == frames) {
      EXPECT_TRUE((*store)->Append(*id, batch, {}).ok());
      batch.clear();
    }
  }
  EXPECT_TRUE((*store)->EndEpisode(*id, 2).ok());
  return file;
}

// A started server of the kitchen that replays `file` and records nothing.
Result<std::unique_ptr<Server>> ReplayServer(const fs::path& file) {
  ServerOptions options;
  options.port = 0;
  options.record_db = file.string();
  options.record = false;
  auto server = testing::CreateServer(KitchenSession(), options);
  if (server.ok()) (*server)->Start();
  return server;
}

TEST(ServerRobustnessTest, AStoreRowThatIsNotUtf8IsAnErrorReplyAndTheServerGoesOn) {
  const fs::path file = EpisodeFile("api_utf8", 10);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "UPDATE episodes SET task = CAST(X'FF6375' AS TEXT)", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  auto server = ReplayServer(file);
  ASSERT_TRUE(server.ok()) << server.error().message;
  const unsigned short port = (*server)->port();
  for (const char* target : {"/api/episodes", "/api/episodes/1", "/api/episodes/1/frames"}) {
    SCOPED_TRACE(target);
    const Http r = Get(port, target);
    EXPECT_EQ(r.status, 500);
    const json body = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(body.is_object()) << r.body;
    EXPECT_EQ(body["message"], file.string() + ": episode 1, column task: not valid UTF-8 (byte 0xFF at offset 0)");
  }
  EXPECT_EQ(Get(port, "/api/session").status, 200) << "the server is still there";
  (*server)->Stop();
}

// The episodes API runs off the network thread: while a 20,000-frame replay is being read and
// sent, the operator's session keeps every tick and every state (judged by the server's own
// tick numbers in the states the operator receives, not by wall time).
TEST(ServerRobustnessTest, ALargeReplayQueryDoesNotStallTheSession) {
  const fs::path file = EpisodeFile("api_large", 20000);
  auto server = ReplayServer(file);
  ASSERT_TRUE(server.ok()) << server.error().message;
  const unsigned short port = (*server)->port();
  Client op(port, "/ws?role=operator");
  ASSERT_EQ(op.ReadType("welcome")["type"], "welcome");
  std::atomic<bool> querying{true};
  std::vector<std::uint64_t> ticks;  // states received while the query ran
  std::thread reader([&] {
    std::uint64_t seq = 0;
    while (querying) {
      op.Send(Input(++seq, {0.5, -0.2, 1.0}));
      const json state = op.ReadType("state");
      ticks.push_back(state["tick"].get<std::uint64_t>());
    }
  });
  const Http replay = Get(port, "/api/episodes/1/frames?limit=20000");
  querying = false;
  reader.join();
  EXPECT_EQ(replay.status, 200);
  const json frames = json::parse(replay.body, nullptr, false);
  ASSERT_TRUE(frames.is_object());
  EXPECT_EQ(frames["tick"].size(), 20000u);
  ASSERT_GE(ticks.size(), 2u);
  std::uint64_t worst = 0;
  for (size_t i = 1; i < ticks.size(); ++i) worst = std::max(worst, ticks[i] - ticks[i - 1]);
  std::printf("states during the replay query: %zu, largest gap %llu ticks\n", ticks.size(),
              static_cast<unsigned long long>(worst));
  // Served on the tick thread, the query would show as one gap as long as itself; on its worker
  // the states keep coming (a loaded machine delays single ticks, which says nothing here).
  const std::uint64_t span = ticks.back() - ticks.front();
  EXPECT_LT(worst, std::max<std::uint64_t>(4, span / 3)) << "the session stalled while the replay was served";
  (*server)->Stop();
}

}  // namespace
}  // namespace deimos::server

namespace deimos::server {
namespace {

// deimos serve --autonomous: while nobody drives, the robot does the task alone (a skill model
// written here as an episode of the cup would give it), people watch it in the state stream,
// and its run is recorded as an episode with its decisions as annotations.
TEST(ServerAutonomousTest, TheRobotActsAloneWhileNobodyDrivesAndItsRunIsAnEpisode) {
  learn::SkillModel skills;
  learn::ObjectSkill cup;
  cup.object = "cup";
  learn::GraspCandidate g;
  g.base = {-0.48, 0.0, 0.0};
  g.torso = 0.2;
  g.arm = "right";
  g.X_OC = MakeTransformRpy(Eigen::Vector3d(-0.042, 0, 0.085), Eigen::Vector3d(M_PI / 2, M_PI / 2, 0));
  g.lift = 0.15;
  cup.grasps = {g};
  learn::PlaceCandidate p;
  p.base = {-0.50, 0.0, 0.0};
  p.arm = "right";
  cup.places = {p};
  cup.grasp_base = learn::Fit({g.base});
  cup.place_base = learn::Fit({p.base});
  skills.objects = {cup};
  const std::string db = (deimos::testing::TempDir("server_autonomous") / "robot.db").string();
  ServerOptions options;
  options.port = 0;
  options.record_db = db;
  options.task = "breakfast";
  options.autonomous = [skills](const session::Session& s) -> Result<std::unique_ptr<session::Commander>> {
    act::ExecutorOptions o;
    o.objects = {"cup"};
    auto e = act::Executor::Create(s, skills, o);
    if (!e.ok()) return e.error();
    return std::unique_ptr<session::Commander>(std::move(e).value());
  };
  auto server = testing::CreateServer(KitchenSession(), options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  (*server)->Start();
  {
    Client spectator((*server)->port(), "/ws?role=spectator");
    const double x0 = spectator.ReadType("state")["base"][0].get<double>();
    // It first backs out of the counter its spawn configuration reaches into, raises its torso
    // (13 mm/s), chooses a base pose, then drives towards the cup (+x): wait for that (the
    // server's own ticks: at most 60 s of them).
    double moved = 0;
    for (int i = 0; i < 90 * 60 && moved < 0.15; ++i) {
      moved = spectator.ReadType("state")["base"][0].get<double>() - x0;
    }
    EXPECT_GE(moved, 0.15) << "the robot never drove towards the cup";
  }
  (*server)->Stop();
  auto store = record::OpenStore(db);
  ASSERT_TRUE(store.ok());
  auto episodes = (*store)->List();
  ASSERT_TRUE(episodes.ok());
  ASSERT_GE(episodes->size(), 1u);
  EXPECT_EQ(episodes->front().task, "breakfast-robot");
  auto events = (*store)->Events(episodes->front().id);
  ASSERT_TRUE(events.ok());
  int decisions = 0;
  for (const record::EventRecord& e : *events) {
    if (e.kind == "annotation" && e.subject.find("\"type\":\"act\"") != std::string::npos) ++decisions;
  }
  EXPECT_GE(decisions, 1) << "the robot's decisions are in its episode";
}

}  // namespace
}  // namespace deimos::server
