// Many rooms in one `deimos serve`: made from the catalog through the API, listed, refused when
// the server is full, closed when left empty; a hostile client in one room never reaches another;
// two `deimos serve` processes recording into one PostgreSQL database share its leaderboard.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <set>
#include <thread>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/embody/script.h"
#include "deimos/record/store.h"
#include "deimos/server/test/serving.h"

namespace deimos::server {
namespace {

namespace fs = std::filesystem;
using testing::Client;
using testing::DriveScript;
using testing::Get;
using testing::Http;
using testing::Input;
using testing::KitchenSession;
using testing::Post;
using testing::Request;
using testing::StateAfter;
using testing::http::verb;
using testing::json;
using testing::KitchenCatalog;

std::unique_ptr<Server> RoomServer(ServerOptions options) {
  options.port = 0;
  options.catalog = KitchenCatalog();
  auto server = testing::CreateServer(KitchenSession(), options);
  EXPECT_TRUE(server.ok()) << server.error().message;
  if (!server.ok()) return nullptr;
  (*server)->Start();
  return std::move(server).value();
}

json Rooms(unsigned short port) { return json::parse(Get(port, "/api/rooms").body); }

bool Listed(unsigned short port, const std::string& id) {
  const Http list = Get(port, "/api/rooms");
  EXPECT_EQ(list.status, 200) << list.body;
  const json rooms = json::parse(list.body);
  for (const json& r : rooms["rooms"]) {
    if (r["id"] == id) return true;
  }
  return false;
}

// Waits (by asking the server, at most a minute) until room `id` is listed or not.
bool WaitListed(unsigned short port, const std::string& id, bool listed) {
  for (int i = 0; i < 1200; ++i) {
    if (Listed(port, id) == listed) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(RoomsTest, RoomsAreMadeFromTheCatalogListedRefusedWhenFullAndClosedWhenLeftEmpty) {
  ServerOptions options;
  options.max_rooms = 3;
  // Long enough that room A, made below, is not closed as never entered before the test gets to
  // enter it (a loaded CI machine took over a second for the requests between); the server
  // looks once a second.
  options.room_idle_close = 3.0;
  auto server = RoomServer(options);
  ASSERT_TRUE(server);
  const unsigned short port = server->port();

  // What the lobby offers: the robot, both kitchens, their task cards.
  json rooms = Rooms(port);
  ASSERT_EQ(rooms["rooms"].size(), 1u);
  EXPECT_EQ(rooms["rooms"][0]["id"], "main");
  EXPECT_EQ(rooms["max_rooms"], 3);
  EXPECT_EQ(rooms["catalog"]["robots"][0]["name"], "pr2");
  ASSERT_EQ(rooms["catalog"]["worlds"].size(), 2u);
  EXPECT_EQ(rooms["catalog"]["worlds"][1]["name"], "kitchen_rearranged");
  std::vector<std::string> tasks;
  for (const json& t : rooms["catalog"]["worlds"][0]["tasks"]) tasks.push_back(t["name"]);
  EXPECT_EQ(tasks, (std::vector<std::string>{"breakfast", "cup-in-drawer", "cup-to-island", "open-drawer"}));

  // A choice that is not there says what is.
  Http bad = Post(port, "/api/rooms", R"({"world": "nowhere"})");
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("world: 'nowhere' is not one of this server's (kitchen, kitchen_rearranged)"), std::string::npos) << bad.body;
  bad = Post(port, "/api/rooms", R"({"task": "juggle"})");
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("breakfast, cup-in-drawer, cup-to-island, open-drawer"), std::string::npos) << bad.body;
  bad = Post(port, "/api/rooms", R"({"colour": "red"})");
  EXPECT_NE(bad.body.find("colour: not a field of a room"), std::string::npos) << bad.body;

  Http made = Post(port, "/api/rooms", R"({"task": "cup-to-island"})");
  ASSERT_EQ(made.status, 201) << made.body;
  const json a = json::parse(made.body);
  const std::string id_a = a["room"]["id"], token_a = a["token"];
  EXPECT_EQ(a["room"]["task"]["name"], "cup-to-island");
  EXPECT_EQ(a["operator_url"], "/?room=" + id_a + "&token=" + token_a);
  made = Post(port, "/api/rooms", R"({"world": "kitchen_rearranged"})");
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string id_b = json::parse(made.body)["room"]["id"];
  EXPECT_NE(id_a, id_b);
  // The main room and two more: full, and it says so.
  Http full = Post(port, "/api/rooms", "{}");
  EXPECT_EQ(full.status, 503);
  EXPECT_NE(full.body.find("the server is full (3 rooms, --max-rooms)"), std::string::npos) << full.body;

  // Each room is its own: its world, its task, its assets; an unknown one is a clear 404.
  const json welcome_b = json::parse(Get(port, "/api/welcome?room=" + id_b).body);
  EXPECT_EQ(welcome_b["world"]["task"]["name"], "breakfast");
  EXPECT_EQ(Get(port, "/robot.glb?room=" + id_b).status, 200);
  Http none = Get(port, "/api/session?room=zz");
  EXPECT_EQ(none.status, 404);
  EXPECT_NE(none.body.find("no room 'zz'"), std::string::npos);

  // Driving room A needs its token; with it, A's robot follows and the main room has no operator.
  EXPECT_ANY_THROW(Client(port, "/ws?room=" + id_a + "&role=operator"));
  {
    Client op(port, "/ws?room=" + id_a + "&role=operator&token=" + token_a);
    const json w = op.ReadType("welcome");
    EXPECT_EQ(w["role"], "operator");
    EXPECT_EQ(w["world"]["task"]["name"], "cup-to-island");
    for (std::uint64_t seq = 1; seq <= 20; ++seq) op.Send(Input(seq, {0.5, -0.3, 1.0}));
    const json state = StateAfter(op, 20);
    EXPECT_EQ(state["input_seq"], 20);
    EXPECT_TRUE(state["operator"]);
    const json session_a = json::parse(Get(port, "/api/session?room=" + id_a).body);
    EXPECT_EQ(session_a["inputs"], 20);
    EXPECT_EQ(session_a["room"], id_a);
    const json main = json::parse(Get(port, "/api/session").body);
    EXPECT_EQ(main["inputs"], 0);
    EXPECT_FALSE(main["operator"]);
    // While someone is in it, a room stays (past its idle time and the server's next look).
    std::this_thread::sleep_for(std::chrono::milliseconds(4500));
    EXPECT_TRUE(Listed(port, id_a));
    op.Close();
  }
  // Left empty: both made rooms close (B was never entered), the main one stays, and a room can
  // be made again.
  EXPECT_TRUE(WaitListed(port, id_a, false));
  EXPECT_TRUE(WaitListed(port, id_b, false));
  EXPECT_TRUE(Listed(port, "main"));
  EXPECT_EQ(Get(port, "/api/session?room=" + id_a).status, 404);
  made = Post(port, "/api/rooms", "{}");
  EXPECT_EQ(made.status, 201) << made.body;
  // The main room closes only with the server.
  EXPECT_EQ(Request(port, verb::delete_, "/api/rooms/main").status, 409);
  const std::string id_c = json::parse(made.body)["room"]["id"], token_c = json::parse(made.body)["token"];
  EXPECT_EQ(Request(port, verb::delete_, "/api/rooms/" + id_c).status, 403);  // not its token
  EXPECT_EQ(Request(port, verb::delete_, "/api/rooms/" + id_c + "?token=" + token_c).status, 200);
  EXPECT_FALSE(Listed(port, id_c));
  server->Stop();
}

TEST(RoomsTest, AHostileClientInOneRoomNeverAffectsAnother) {
  const fs::path dir = deimos::testing::TempDir("rooms_hostile");
  ServerOptions options;
  options.record_db = (dir / "episodes.db").string();
  auto server = RoomServer(options);
  ASSERT_TRUE(server);
  const unsigned short port = server->port();
  const json a = json::parse(Post(port, "/api/rooms", "{}").body), b = json::parse(Post(port, "/api/rooms", "{}").body);
  const std::string id_a = a["room"]["id"], token_a = a["token"], id_b = b["room"]["id"], token_b = b["token"];

  // B: an operator driving, a spectator with B's own spectator token watching.
  Client op_b(port, "/ws?room=" + id_b + "&role=operator&token=" + token_b);
  Client watch_b(port, "/ws?room=" + id_b + "&token=" + std::string(b["spectator_token"]));
  std::uint64_t seq_b = 0;
  for (; seq_b < 30; ++seq_b) op_b.Send(Input(seq_b + 1, {0.5, -0.3, 1.0}));
  json state_b = StateAfter(op_b, seq_b);
  // The episode opens once the store has (on its own thread: a loaded machine takes longer),
  // judged by the states, within 900 more inputs.
  for (int more = 0; more < 900 && !state_b["recording"].is_number(); more += 30) {
    for (int k = 0; k < 30; ++k, ++seq_b) op_b.Send(Input(seq_b + 1, {0.5, -0.3, 1.0}));
    state_b = StateAfter(op_b, seq_b);
  }
  const auto episode_b = state_b["recording"];
  ASSERT_TRUE(episode_b.is_number()) << state_b.dump();

  // A's operator, hostile: junk, huge and non-finite messages, a reset, recording off, in its own room.
  Client hostile(port, "/ws?room=" + id_a + "&role=operator&token=" + token_a);
  hostile.ReadType("welcome");
  for (const std::string& junk : {std::string("not json"), std::string("{}"), std::string(200000, '['),
                                  std::string(R"({"type":"input","seq":1,"t":0,"head":{"p":[NaN,0,0],"q":[0,0,0,1]}})"),
                                  std::string(R"({"type":"reset_world"})"), std::string(R"({"type":"recording","record":false})"),
                                  std::string(R"({"type":"input","seq":2,"t":0.1,"head":{"p":[0,0,1e308],"q":[0,0,0,1]},"hands":[null,null]})")}) {
    hostile.Send(junk);
  }
  // ... and then at B with A's token: it may watch (an open server) but never drive, note, switch or close.
  EXPECT_ANY_THROW(Client(port, "/ws?room=" + id_b + "&role=operator&token=" + token_a));
  Client peek(port, "/ws?room=" + id_b + "&token=" + token_a);
  peek.ReadType("welcome");
  peek.Send(R"({"type":"input","seq":999,"t":0,"head":{"p":[0,0,1.6],"q":[0,0,0,1]},"hands":[null,null]})");
  peek.Send(R"({"type":"reset_world"})");
  peek.Send(R"({"type":"annotate","text":"hostile"})");
  EXPECT_NE(peek.ReadType("error")["message"].get<std::string>().find("a spectator cannot drive"), std::string::npos);
  EXPECT_EQ(Post(port, "/api/recording?room=" + id_b + "&token=" + token_a, R"({"record": false})").status, 403);
  EXPECT_EQ(Post(port, "/api/annotation?room=" + id_b + "&token=" + token_a, R"({"text": "hostile"})").status, 403);
  EXPECT_EQ(Request(port, verb::delete_, "/api/rooms/" + id_b + "?token=" + token_a).status, 403);
  for (const char* id : {"..%2Fmain", "main%00", "r999", "%ff"}) EXPECT_EQ(Get(port, std::string("/api/session?room=") + id).status, 404);

  // B went on untouched: every one of its inputs applied in order, the same episode, recording on.
  for (; seq_b < 60; ++seq_b) op_b.Send(Input(seq_b + 1, {0.5, -0.3, 1.0 + 0.002 * seq_b}));
  state_b = StateAfter(op_b, seq_b);
  EXPECT_EQ(state_b["input_seq"], 60);
  EXPECT_EQ(state_b["recording"], episode_b);
  EXPECT_EQ(state_b["recording_state"], "recording");
  const json session_b = json::parse(Get(port, "/api/session?room=" + id_b).body);
  EXPECT_EQ(session_b["inputs"], 60);
  const json session_a = json::parse(Get(port, "/api/session?room=" + id_a).body);
  EXPECT_GE(session_a["rejected"].get<int>(), 4);  // A's junk is A's
  const json recording_b = json::parse(Get(port, "/api/recording?room=" + id_b).body);
  EXPECT_TRUE(recording_b["record"]);
  // The spectator of B saw B's states throughout, never an error.
  EXPECT_EQ(watch_b.Read()["type"], "welcome");
  for (int i = 0; i < 20; ++i) EXPECT_EQ(watch_b.Read()["type"], "state");
  op_b.Close();
  watch_b.Close();
  peek.Close();
  hostile.Close();
  server->Stop();
}

TEST(RoomsTest, ATaskDoneInARoomIsAnEpisodeWithItsOutcomeScoreAndPlayerOnTheLeaderboard) {
  const fs::path dir = deimos::testing::TempDir("rooms_task");
  const std::string db = (dir / "episodes.db").string();
  ServerOptions options;
  options.record_db = db;
  auto server = RoomServer(options);
  ASSERT_TRUE(server);
  const unsigned short port = server->port();
  const json made = json::parse(Post(port, "/api/rooms", R"({"task": "cup-to-island"})").body);
  const std::string id = made["room"]["id"], token = made["token"];
  const RigidTransform X_WS = KitchenCatalog()->worlds()[0].model->X_WB_start;
  {
    Client op(port, "/ws?room=" + id + "&role=operator&token=" + token);
    op.ReadType("welcome");
    op.Send(R"({"type":"player","name":"blue-heron"})");
    std::uint64_t seq = 0;
    const json state = DriveScript(op, "cup_to_island", X_WS, seq);
    ASSERT_TRUE(state["task"].is_object()) << state.dump();
    EXPECT_EQ(state["task"]["done"], true) << "the cup is on its place on the island, as the simulation judges it";
    op.Close();
  }
  // A second attempt that is left before it is done: its episode says so.
  {
    Client op(port, "/ws?room=" + id + "&role=operator&token=" + token);
    op.ReadType("welcome");
    op.Send(R"({"type":"player","name":"bad\u0001name"})");
    EXPECT_NE(op.ReadType("error")["message"].get<std::string>().find("name: expected a pseudonym"), std::string::npos);
    for (std::uint64_t seq = 1; seq <= 30; ++seq) op.Send(Input(seq, {0.5, -0.3, 1.0}));
    const json state = StateAfter(op, 30);
    EXPECT_EQ(state["input_seq"], 30) << state.dump();
    op.Close();
  }
  // Both episodes in the store, labelled: task, outcome, score, player.
  std::vector<record::EpisodeInfo> episodes;
  for (int i = 0; i < 600; ++i) {  // the second one's last commit
    auto store = record::OpenStore(db);
    ASSERT_TRUE(store.ok());
    auto list = (*store)->List();
    ASSERT_TRUE(list.ok());
    episodes = *list;
    if (episodes.size() == 2 && episodes[1].complete) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(episodes.size(), 2u);
  EXPECT_EQ(episodes[0].task, "cup-to-island");
  EXPECT_EQ(episodes[0].outcome, "success");
  EXPECT_EQ(episodes[0].player, "blue-heron");
  const json score = json::parse(episodes[0].score);
  EXPECT_EQ(score["done"], true);
  EXPECT_EQ(score["placed"], 1);
  EXPECT_GT(score["seconds"].get<double>(), 1.0);
  EXPECT_EQ(episodes[1].outcome, "unfinished");
  EXPECT_EQ(episodes[1].player, "") << "a refused name is no name";
  // The leaderboard from the store, and the same through the CLI's list.
  const json board = json::parse(Get(port, "/api/leaderboard?task=cup-to-island").body);
  ASSERT_EQ(board["rows"].size(), 1u) << board.dump();
  EXPECT_EQ(board["rows"][0]["player"], "blue-heron");
  EXPECT_EQ(board["rows"][0]["attempts"], 1) << board.dump();
  EXPECT_DOUBLE_EQ(board["rows"][0]["seconds"].get<double>(), score["seconds"].get<double>());
  EXPECT_EQ(json::parse(Get(port, "/api/leaderboard?task=breakfast").body)["rows"].size(), 0u);
  // What a learner selects: the successes of the task, from the command line.
  auto run = [&](const std::string& args) {
    std::string out;
    FILE* p = popen((std::string(DEIMOS_BINARY) + " episodes --db " + db + " " + args + " 2>&1").c_str(), "r");
    char buf[4096];
    while (p && fgets(buf, sizeof buf, p)) out += buf;
    if (p) pclose(p);
    return out;
  };
  const std::string successes = run("list --task cup-to-island --outcome success");
  EXPECT_NE(successes.find("blue-heron"), std::string::npos) << successes;
  EXPECT_EQ(successes.find("unfinished"), std::string::npos) << successes;
  EXPECT_NE(run("list --outcome unfinished").find("unfinished"), std::string::npos);
  const std::string board_text = run("leaderboard --task cup-to-island");
  EXPECT_NE(board_text.find("   1  blue-heron"), std::string::npos) << board_text;
  server->Stop();
}

// A `deimos serve` process of its own (the real binary), on a free port it prints; stopped as
// Ctrl+C stops it (SIGTERM), which finishes what it records.
class ServeProcess {
 public:
  explicit ServeProcess(const std::vector<std::string>& args) {
    int out[2];
    if (::pipe(out) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlives a test that crashed
      ::dup2(out[1], 1);
      ::close(out[0]);
      ::close(out[1]);
      std::vector<std::string> all{DEIMOS_BINARY, "serve"};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (std::string& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(DEIMOS_BINARY, argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    out_ = ::fdopen(out[0], "r");
    char line[4096];
    const std::string open = "open http://localhost:";
    while (out_ && std::fgets(line, sizeof line, out_)) {
      printed_ += line;
      const std::string l(line);
      if (const size_t k = l.find(open); k != std::string::npos) {
        port_ = static_cast<unsigned short>(std::stoi(l.substr(k + open.size())));
        break;
      }
    }
  }
  ~ServeProcess() { Stop(); }
  unsigned short port() const { return port_; }
  const std::string& printed() const { return printed_; }
  // Its exit status (-1 if it was not running); what it printed is in printed().
  int Stop() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGTERM);
    char line[4096];
    while (out_ && std::fgets(line, sizeof line, out_)) printed_ += line;
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    if (out_) std::fclose(out_);
    out_ = nullptr;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

 private:
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  unsigned short port_ = 0;
  std::string printed_;
};

// A collection week: two `deimos serve` processes on their own ports record into one PostgreSQL
// database at the same time, a person in a room of their own on each doing the same task. The
// episodes' ids never collide, each server's leaderboard shows both people, and the command line
// selects the successes of the task.
// `deimos serve --robot R` for a robot the project has no profile for: it serves the profile
// `deimos profile` proposes (Fetch: one arm on a mobile base, a torso lift and a pan/tilt head)
// and says so.
TEST(RoomsTest, ServeWithoutAProfileServesTheProposedOne) {
  const fs::path shared = deimos::testing::SharedDir() / "robots";
  ServeProcess fetch({"--port", "0", "--no-record", "--tick-threads", "1", "--robot",
                      (shared / "fetch_description/robots/fetch.urdf").string(), "--package-path", shared.string()});
  ASSERT_GT(fetch.port(), 0) << fetch.printed();
  EXPECT_NE(fetch.printed().find("no profile for fetch; using the one deimos profile proposes"), std::string::npos) << fetch.printed();
  EXPECT_NE(fetch.printed().find("arm arm: torso_lift_link -> wrist_roll_link (7 joints)"), std::string::npos) << fetch.printed();
  const json welcome = json::parse(Get(fetch.port(), "/api/welcome").body);
  EXPECT_EQ(welcome["robot"]["name"], "fetch");
  // A --room-robot without one is offered in the lobby the same way (Panda beside the PR2).
  ServeProcess panda({"--port", "0", "--no-record", "--tick-threads", "1", "--room-robot",
                      (deimos::testing::SharedDir() / deimos::testing::kSharedRobots[1].path).string(), "--package-path", shared.string()});
  ASSERT_GT(panda.port(), 0) << panda.printed();
  EXPECT_NE(panda.printed().find("no profile for panda; using the one deimos profile proposes"), std::string::npos) << panda.printed();
  const json rooms = json::parse(Get(panda.port(), "/api/rooms").body);
  std::vector<std::string> robots;
  for (const json& r : rooms["catalog"]["robots"]) robots.push_back(r["name"]);
  EXPECT_EQ(robots, (std::vector<std::string>{"pr2", "panda"}));
  EXPECT_EQ(panda.Stop(), 0);
  ASSERT_EQ(welcome["robot"]["arms"].size(), 1u);
  EXPECT_EQ(welcome["robot"]["arms"][0]["tip"], "wrist_roll_link");
  EXPECT_EQ(welcome["robot"]["eye_link"], "head_camera_rgb_frame");
  EXPECT_EQ(fetch.Stop(), 0);
}

TEST(RoomsTest, TwoServeProcessesRecordIntoOnePostgresqlDatabaseAndShareItsLeaderboard) {
  const std::string db = deimos::testing::StoreFor("postgresql", "rooms_processes");
  ASSERT_FALSE(db.empty()) << "the test script starts PostgreSQL (scripts/postgres start main)";
  std::vector<std::unique_ptr<ServeProcess>> stations;
  // The second one also offers TIAGo dual (a shared robot, with the project's profile for it).
  const fs::path shared = deimos::testing::SharedDir();
  for (int i = 0; i < 2; ++i) {
    std::vector<std::string> args{"--port", "0", "--db", db, "--tick-threads", "1"};
    if (i == 1) {
      args.insert(args.end(), {"--room-robot", (shared / deimos::testing::kSharedRobots[5].path).string(), "--package-path",
                               (shared / "robots").string()});
    }
    stations.push_back(std::make_unique<ServeProcess>(args));
    ASSERT_GT(stations.back()->port(), 0) << "deimos serve did not start:\n" << stations.back()->printed();
  }
  const RigidTransform X_WS = KitchenCatalog()->worlds()[0].model->X_WB_start;
  const std::vector<std::string> players{"station-a-heron", "station-b-otter"};
  std::vector<json> last(2);
  std::vector<std::thread> operators;
  for (int i = 0; i < 2; ++i) {
    operators.emplace_back([&, i] {
      const unsigned short port = stations[i]->port();
      const json made = json::parse(Post(port, "/api/rooms", R"({"task": "cup-to-island"})").body);
      Client op(port, "/ws?room=" + made["room"]["id"].get<std::string>() + "&role=operator&token=" + made["token"].get<std::string>());
      op.ReadType("welcome");
      op.Send(json{{"type", "player"}, {"name", players[i]}}.dump());
      std::uint64_t seq = 0;
      last[i] = DriveScript(op, "cup_to_island", X_WS, seq);
      op.Close();  // the turn ends: the episode is finished
    });
  }
  for (auto& t : operators) t.join();
  for (int i = 0; i < 2; ++i) EXPECT_EQ(last[i]["task"]["done"], true) << "station " << i << ": " << last[i].dump();
  // Both episodes complete in the one database (each server commits its own in the background).
  std::vector<record::EpisodeInfo> episodes;
  for (int i = 0; i < 600; ++i) {
    auto store = record::OpenStore(db);
    ASSERT_TRUE(store.ok()) << store.error().message;
    episodes.clear();
    auto list = (*store)->List();
    ASSERT_TRUE(list.ok()) << list.error().message;
    for (const record::EpisodeInfo& e : *list) {
      if (e.complete && e.outcome == "success") episodes.push_back(e);
    }
    if (episodes.size() == 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(episodes.size(), 2u);
  EXPECT_NE(episodes[0].id, episodes[1].id) << "no two episodes share an id";
  std::set<std::string> who;
  for (const record::EpisodeInfo& e : episodes) {
    who.insert(e.player);
    EXPECT_EQ(e.task, "cup-to-island");
  }
  EXPECT_EQ(who, (std::set<std::string>{players.begin(), players.end()}));
  // Each server's leaderboard reads the shared store: both people, whichever server is asked.
  for (const auto& station : stations) {
    const json board = json::parse(Get(station->port(), "/api/leaderboard?task=cup-to-island").body);
    std::set<std::string> ranked;
    for (const json& row : board["rows"]) ranked.insert(row["player"].get<std::string>());
    EXPECT_EQ(ranked, who) << board.dump();
  }
  // What a learner selects from the command line: the task's successes, both stations'.
  const auto listed = deimos::testing::RunCommand(std::string(DEIMOS_BINARY) + " episodes --db '" + db +
                                                  "' list --task cup-to-island --outcome success");
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  for (const std::string& p : players) EXPECT_NE(listed.out.find(p), std::string::npos) << listed.out;
  // The lobby of the second offers both robots, and a room of TIAGo dual is made on request.
  std::vector<std::string> robots;
  const json offered = Rooms(stations[1]->port());
  for (const json& r : offered["catalog"]["robots"]) robots.push_back(r["name"]);
  EXPECT_EQ(robots, (std::vector<std::string>{"pr2", "tiago_dual"}));
  EXPECT_EQ(Rooms(stations[0]->port())["catalog"]["robots"].size(), 1u);
  const Http tiago = Post(stations[1]->port(), "/api/rooms", R"({"robot": "tiago_dual", "task": "open-drawer"})");
  ASSERT_EQ(tiago.status, 201) << tiago.body;
  const json room = json::parse(tiago.body);
  EXPECT_EQ(room["room"]["robot"], "tiago_dual");
  {
    Client watch(stations[1]->port(), "/ws?room=" + room["room"]["id"].get<std::string>() + "&role=spectator&token=" +
                                          room["spectator_token"].get<std::string>());
    const json welcome = watch.ReadType("welcome");
    EXPECT_EQ(welcome["robot"]["name"], "tiago_dual");
    EXPECT_EQ(welcome["world"]["task"]["name"], "open-drawer");
    const std::string in_room = "?room=" + room["room"]["id"].get<std::string>() + "&token=" + room["spectator_token"].get<std::string>();
    const Http body = Get(stations[1]->port(), welcome["robot"]["glb"].get<std::string>() + in_room);
    EXPECT_EQ(body.status, 200) << "its body is served";
    EXPECT_NE(body.body, Get(stations[1]->port(), "/robot.glb").body) << "TIAGo's, not the main room's PR2";
    watch.Close();
  }
  const auto bad = deimos::testing::RunCommand(std::string(DEIMOS_BINARY) + " serve --port 0 --no-record --room-robot /tmp/nowhere/robot.urdf");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--room-robot /tmp/nowhere/robot.urdf: the project has no profile"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find(", and none could be proposed (/tmp/nowhere/robot.urdf"), std::string::npos) << bad.err;
  for (auto& station : stations) {
    EXPECT_EQ(station->Stop(), 0) << station->printed();
    EXPECT_NE(station->printed().find("deimos serve: stopped after"), std::string::npos) << station->printed();
  }
}

}  // namespace
}  // namespace deimos::server
