// deimos serve: the person steps inside the robot (the server of issue 7).
#include <csignal>
#include <fstream>
#include <iostream>

#include "cli_common.h"
#include "deimos/act/executor.h"
#include "deimos/learn/skill_model.h"
#include "deimos/record/store.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/profile_guess.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/server/http_server.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

struct ServeArgs {
  fs::path world, robot, profile, web;
  std::vector<fs::path> package_path;
  std::string bind = "127.0.0.1";
  int port = 8080;
  std::string token;
  fs::path tls_cert, tls_key;
  bool tls_self_signed = false;
  MappingArgs mapping;
  std::string db = "episodes.db";
  fs::path spill_dir = ".";
  bool no_record = false, paused = false;
  std::string task;
  std::int64_t replay = 0;  ///< deimos episodes replay: print this episode's replay page
  fs::path autonomous;      ///< a skill model: the robot does the task alone while nobody drives
  std::string tick_phase = "input";
  double input_grace = 1.5;
  std::string spectator_token;
  int max_spectators = 64;
  fs::path task_card;
  std::vector<fs::path> room_worlds;
  std::vector<std::string> room_robots;  // URDF or URDF=PROFILE
  int max_rooms = 8;
  double room_idle_close = 300;
  int tick_threads = 0;
};

server::Server* g_server = nullptr;

void OnSignal(int) {
  if (g_server) g_server->RequestStop();
}

// Proposes a profile for `urdf` (embody::ProposeProfile), prints its findings and writes it to
// a temporary file; returns the file.
Result<fs::path> ProposeProfileFile(const fs::path& urdf, const std::vector<fs::path>& package_path) {
  model::UrdfLoadOptions options;
  options.package_path = package_path;
  options.resolve_resources = false;
  Diagnostics d;
  auto robot = model::LoadUrdfFile(urdf, options, d);
  if (!robot.ok()) return robot.error();
  auto proposed = embody::ProposeProfile(**robot);
  if (!proposed.ok()) return proposed.error();
  const fs::path file = fs::temp_directory_path() / ("deimos-proposed-" + (*robot)->name() + ".json");
  std::ofstream out(file);
  out << proposed->json;
  if (!out.flush()) return Error{ErrorCode::kIo, "cannot write " + file.string()};
  std::cout << "deimos serve: no profile for " << (*robot)->name() << "; using the one deimos profile proposes (" << file.string()
            << "):\n";
  for (const embody::ProfileFinding& f : proposed->findings) {
    std::cout << "  " << f.part << ": " << f.choice << "  [" << f.confidence << "]\n";
  }
  return file;
}

// A robot's profile when none is given: the project's profiles/<the URDF's file name>.json, else
// the proposal (ProposeProfileFile). `looked` is set to the project's file looked for.
Result<fs::path> ProfileOf(const fs::path& urdf, const fs::path& data, const std::vector<fs::path>& package_path, fs::path& looked) {
  looked = data / "profiles" / (urdf.stem().string() + ".json");
  if (fs::is_regular_file(looked)) return looked;
  return ProposeProfileFile(urdf, package_path);
}

int Run(const ServeArgs& args) {
  const fs::path data = DataDir();
  const fs::path world_path = args.world.empty() ? data / "worlds/kitchen/kitchen.json" : args.world;
  const fs::path robot_path = args.robot.empty() ? data / "robots/pr2/pr2.urdf" : args.robot;
  // The profile: given; else the project's for this robot (profiles/<its file name>.json);
  // else the one `deimos profile` proposes from its URDF, written beside the other temporary files.
  fs::path profile_path = args.profile;
  if (profile_path.empty()) {
    fs::path looked;
    auto found = ProfileOf(robot_path, data, args.package_path, looked);
    if (!found.ok()) {
      std::cerr << "deimos serve: --robot " << robot_path.string() << ": no profile given or in the project (" << looked.string()
                << "), and none could be proposed: " << found.error().message << "\n";
      return 2;
    }
    profile_path = *found;
  }
  const fs::path web = args.web.empty() ? data / "web/dist" : args.web;
  if (args.port < 0 || args.port > 65535) {
    std::cerr << "deimos serve: --port " << args.port << ": expected 0 .. 65535\n";
    return 2;
  }
  Diagnostics diagnostics;
  session::SessionOptions session_options;
  ApplyMappingArgs(args.mapping, session_options.mapping);
  // What rooms are made of: the served robot; the served world and the others offered (the
  // project's kitchen and its rearranged one by default); each world's task cards.
  std::vector<fs::path> worlds = {world_path};
  if (!args.room_worlds.empty()) {
    worlds.insert(worlds.end(), args.room_worlds.begin(), args.room_worlds.end());
  } else if (args.world.empty()) {
    worlds.push_back(data / "worlds/kitchen/kitchen_rearranged.json");
  }
  // And the robots: the served one, then each --room-robot (its profile given, or the project's
  // profiles/<the URDF's file name>.json, or the one deimos profile proposes).
  std::vector<session::CatalogRobot> robots = {{robot_path, profile_path}};
  for (const std::string& r : args.room_robots) {
    const size_t eq = r.find('=');
    const fs::path urdf = r.substr(0, eq);
    fs::path profile = eq == std::string::npos ? fs::path() : fs::path(r.substr(eq + 1));
    if (profile.empty()) {
      fs::path looked;
      auto found = ProfileOf(urdf, data, args.package_path, looked);
      if (!found.ok()) {
        std::cerr << "deimos serve: --room-robot " << r << ": the project has no profile " << looked.string()
                  << ", and none could be proposed (" << found.error().message << "); give one: --room-robot " << r
                  << "=PROFILE.json (docs/profiles.md)\n";
        return 2;
      }
      profile = *found;
    }
    robots.push_back({urdf, profile});
  }
  auto catalog = session::Catalog::Load(robots, worlds, args.package_path, diagnostics, session_options);
  if (!catalog.ok()) {
    std::cerr << diagnostics.Format() << "deimos serve: " << catalog.error().message << "\n";
    return 1;
  }
  auto made = (*catalog)->Create("", "", "");
  if (!made.ok()) {
    std::cerr << "deimos serve: " << made.error().message << "\n";
    return 1;
  }
  std::unique_ptr<session::Session> session = std::move(made->session);
  const std::string robot_name = session->mapping().robot().name(), world_name = session->sim_model().world().name;
  if (!fs::is_regular_file(web / "index.html")) {
    std::cerr << "deimos serve: warning: no web client in " << web << " (scripts/setup builds it); serving the API and "
              << "the WebSocket only\n";
  }
  server::ServerOptions server_options;
  server_options.bind = args.bind;
  server_options.port = static_cast<unsigned short>(args.port);
  server_options.web_root = fs::is_regular_file(web / "index.html") ? web : fs::path();
  server_options.token = args.token;
  server_options.spectator_token = args.spectator_token;
  server_options.max_spectators = args.max_spectators;
  server_options.tls_cert = args.tls_cert;
  server_options.tls_key = args.tls_key;
  server_options.tls_self_signed = args.tls_self_signed;
  if (!args.no_record) server_options.record_db = args.db;
  server_options.record = !args.paused;
  server_options.task = args.task;
  server_options.task_card = made->task;  // the world's first task card
  if (!args.task_card.empty()) {
    auto card = session::LoadTaskCard(args.task_card, session->sim_model().world());
    if (!card.ok()) {
      std::cerr << "deimos serve: --task-card " << card.error().message << "\n";
      return 1;
    }
    server_options.task_card = std::move(card).value();
  }
  if (server_options.task.empty()) server_options.task = server_options.task_card.name;
  server_options.catalog = *catalog;
  server_options.max_rooms = args.max_rooms;
  server_options.room_idle_close = args.room_idle_close;
  server_options.tick_threads = args.tick_threads;
  server_options.spill_dir = args.spill_dir;
  server_options.software = std::string("deimos ") + DEIMOS_VERSION;
  server_options.tick_phase = args.tick_phase == "fixed" ? server::TickPhase::kFixed : server::TickPhase::kInput;
  server_options.input_grace = args.input_grace;
  if (!args.autonomous.empty()) {
    auto skills = learn::LoadSkills(args.autonomous);
    if (!skills.ok()) {
      std::cerr << "deimos serve: --autonomous: " << skills.error().message << "\n";
      return 1;
    }
    auto model = std::make_shared<learn::SkillModel>(std::move(skills).value());
    auto runs = std::make_shared<std::uint64_t>(0);
    server_options.autonomous = [model, runs](const session::Session& s) -> Result<std::unique_ptr<session::Commander>> {
      act::ExecutorOptions o;
      o.seed = ++*runs;
      auto e = act::Executor::Create(s, *model, o);
      if (!e.ok()) return e.error();
      return std::unique_ptr<session::Commander>(std::move(e).value());
    };
  }
  auto server = server::Server::Create(std::move(session), server_options, diagnostics);
  if (!server.ok()) {
    std::cerr << "deimos serve: " << server.error().message << "\n";
    return 1;
  }
  g_server = server->get();
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  (*server)->Start();
  const std::string host = args.bind == "127.0.0.1" || args.bind == "::1" ? "localhost"
                           : args.bind == "0.0.0.0" || args.bind == "::" ? "THIS-MACHINE'S-ADDRESS"
                                                                         : args.bind;
  const std::string token = args.token.empty() ? "" : "?token=" + args.token;
  const std::string scheme = (*server)->tls() ? "https" : "http";
  std::cout << "deimos serve: " << robot_name << " in " << world_name << ", " << session_options.rate << " Hz, "
            << Describe(args.mapping) << "\n"
            << "  open " << scheme << "://" << host << ":" << (*server)->port() << "/" << token
            << "  (a headset browser: Enter VR; a desktop browser: keyboard and mouse)\n"
            << "  spectators: " << scheme << "://" << host << ":" << (*server)->port() << "/"
            << (!args.spectator_token.empty() ? "?token=" + args.spectator_token + "&" : token.empty() ? "?" : token + "&")
            << "role=spectator\n"
            << "  lobby (rooms of their own, up to " << args.max_rooms << "; the leaderboard): " << scheme << "://" << host << ":"
            << (*server)->port() << "/lobby.html" << token << "\n";
  if (!(*server)->tls_fingerprint().empty()) {
    std::cout << "  self-signed certificate, SHA-256 " << (*server)->tls_fingerprint()
              << "\n  (the browser warns once; check this fingerprint in its certificate details, then proceed)\n";
  }
  if (!args.no_record) {
    const std::string where = record::IsDatabaseUrl(args.db) ? record::Redacted(args.db) : fs::absolute(args.db).string();
    std::cout << "  "
              << (args.paused ? "ready to record (switched on from the client: P, or the headset's left grip held; "
                                "or POST /api/recording)"
                              : "recording")
              << " each operator's session into " << where << " (deimos episodes --db " << (record::IsDatabaseUrl(args.db) ? "URL" : args.db)
              << " list)\n";
  }
  std::cout << "  replay recorded episodes: " << scheme << "://" << host << ":" << (*server)->port() << "/replay.html"
            << (args.replay > 0 ? "?episode=" + std::to_string(args.replay) + (token.empty() ? "" : "&" + token.substr(1)) : token)
            << "\n  Ctrl+C stops\n" << std::flush;
  for (const auto& d : diagnostics.entries()) std::cerr << "warning: " << d.message << "\n";
  (*server)->Wait();
  g_server = nullptr;
  std::cout << "deimos serve: stopped after " << (*server)->stats().ticks.load() << " ticks\n";
  return 0;
}

}  // namespace

int ServeReplay(const std::string& db, std::int64_t episode, const fs::path& robot, const fs::path& profile,
                const fs::path& world, int port) {
  ServeArgs args;
  args.db = db;
  args.paused = true;  // a replay server records nothing unless asked
  args.replay = episode;
  args.robot = robot;
  args.profile = profile;
  args.world = world;
  args.port = port;
  return Run(args);
}

void AddServeCommand(CLI::App& app) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = app.add_subcommand("serve", "Serve the robot in its world to WebXR and desktop browsers (docs/protocol.md)");
  cmd->add_option("--world", args->world, "world file or furniture URDF (default: the project's kitchen)");
  cmd->add_option("--robot", args->robot, "robot URDF (default: the project's PR2)");
  cmd->add_option("--profile", args->profile, "robot profile (default: the project's profiles/<the URDF's file name>.json, else the one deimos profile proposes)");
  cmd->add_option("--package-path", args->package_path, "folders holding ROS packages, for package:// URIs (repeatable)");
  cmd->add_option("--bind", args->bind, "address to listen on (default 127.0.0.1; others need TLS and --token, see README)");
  cmd->add_option("--tls-cert", args->tls_cert, "serve HTTPS/WSS with this PEM certificate chain (with --tls-key)");
  cmd->add_option("--tls-key", args->tls_key, "the PEM private key of --tls-cert");
  cmd->add_flag("--tls-self-signed", args->tls_self_signed, "serve HTTPS/WSS with a certificate made at start-up");
  cmd->add_option("--port", args->port, "port (default 8080; 0: any free one)");
  cmd->add_option("--token", args->token, "a token clients must give (?token=...) to connect; the operator's");
  cmd->add_option("--spectator-token", args->spectator_token,
                  "with --token: a second token that lets a client watch, not drive (give it to spectators)");
  cmd->add_option("--max-spectators", args->max_spectators, "spectators at most; more are told the room is full (default 64)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--web", args->web, "the built web client (default: web/dist beside the binary's repository)");
  AddMappingArgs(*cmd, args->mapping);
  cmd->add_option("--db", args->db,
                  "where each operator session is recorded: a SQLite file (default: episodes.db) or postgresql://...");
  cmd->add_flag("--no-record", args->no_record, "never record");
  cmd->add_flag("--record-paused", args->paused, "start with recording switched off (the client or the API switches it on)");
  cmd->add_option("--spill-dir", args->spill_dir,
                  "where an episode goes on when a postgresql:// database is away too long (default: here)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--autonomous", args->autonomous,
                  "a skill model (deimos learn): the robot does the world's task alone while nobody drives, run after run");
  cmd->add_option("--task", args->task, "the task label of the recorded episodes (the client can change it)");
  cmd->add_option("--task-card", args->task_card,
                  "what the operator is asked to do: a task card (worlds/kitchen/tasks/*.json; default: the world's whole task)");
  cmd->add_option("--tick-phase", args->tick_phase,
                  "input: a tick starts as the operator's input arrives (default); fixed: ticks on a fixed grid take "
                  "the newest input (up to a tick later)")
      ->check(CLI::IsMember({"input", "fixed"}));
  cmd->add_option("--input-grace", args->input_grace,
                  "with --tick-phase input: how long a tick waits for its input past its time, in ticks (default 1.5)")
      ->check(CLI::Range(0.0, 90.0));
  cmd->add_option("--room-world", args->room_worlds,
                  "a world the lobby offers for new rooms, beside --world (repeatable; default: the project's kitchen "
                  "and its rearranged one)");
  cmd->add_option("--room-robot", args->room_robots,
                  "a robot the lobby offers for new rooms, beside --robot: URDF=PROFILE, or URDF alone with the project's "
                  "profiles/<its file name>.json (repeatable; its meshes' packages in --package-path)");
  cmd->add_option("--max-rooms", args->max_rooms, "rooms at most, the main one included; more are refused (default 8)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--room-idle-close", args->room_idle_close,
                  "a room made from the lobby closes when nobody has been in it this long, s (default 300)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--tick-threads", args->tick_threads, "the worker threads the rooms tick on (default: one per core)")
      ->check(CLI::Range(0, 256));
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
