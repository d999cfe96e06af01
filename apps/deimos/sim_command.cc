// deimos sim: a scripted operator inside the robot in a world, headless; prints what happened.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include "cli_common.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/script.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"
#include "deimos/session/session.h"
#include "deimos/session/task_card.h"
#include "deimos/session/task_judge.h"
#include "deimos/session/tick.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

struct SimArgs {
  fs::path world, robot, profile, script, mjcf, task_card;
  std::string record;
  std::string task;
  bool realtime = false;
  std::vector<fs::path> package_path;
  bool json = false;
  MappingArgs mapping;
  double duration = 0;
  double rate = 90;
};

void PrintDiagnostics(const Diagnostics& d) {
  if (!d.empty()) std::cerr << d.Format();
}

int Run(const SimArgs& args) {
  const fs::path data = DataDir();
  const fs::path world_path = args.world.empty() ? data / "worlds/kitchen/kitchen.json" : args.world;
  const fs::path robot_path = args.robot.empty() ? data / "robots/pr2/pr2.urdf" : args.robot;
  const fs::path profile_path = args.profile.empty() ? data / "profiles/pr2.json" : args.profile;
  Diagnostics diagnostics;
  session::SessionOptions session_options;
  session_options.rate = args.rate;
  ApplyMappingArgs(args.mapping, session_options.mapping);
  auto session = session::Session::Load(robot_path, profile_path, world_path, args.package_path, diagnostics, session_options);
  if (!session.ok()) {
    PrintDiagnostics(diagnostics);
    std::cerr << "deimos sim: " << session.error().message << "\n";
    return 1;
  }
  session::Session& s = **session;
  const sim::WorldModel* world = &s.sim_model().world();
  if (!args.mjcf.empty()) {
    std::ofstream out(args.mjcf);
    out << s.sim_model().mjcf();
    if (!out.flush()) {
      std::cerr << "deimos sim: cannot write " << args.mjcf << "\n";
      return 1;
    }
  }
  std::unique_ptr<embody::ScriptedOperator> op;
  std::string script_name = "-";
  if (!args.script.empty()) {
    auto script = embody::LoadScript(args.script, world->X_WB_start, args.rate);
    if (!script.ok()) {
      std::cerr << "deimos sim: " << script.error().message << "\n";
      return 1;
    }
    script_name = script->name;
    op = std::move(script->op);
  } else {
    op = std::make_unique<embody::ScriptedOperator>(embody::VirtualPerson{}, args.rate);  // a person standing still
  }
  if (args.duration > 0) op->Wait(args.duration);
  // A task card judges the run as the task game would (when it became done, and how it ends).
  std::optional<session::TaskCard> card;
  if (!args.task_card.empty()) {
    auto loaded = session::LoadTaskCard(args.task_card, *world);
    if (!loaded.ok()) {
      std::cerr << "deimos sim: " << loaded.error().message << "\n";
      return 1;
    }
    card = std::move(loaded).value();
  }
  session::TaskProgress attempt = card ? session::TaskProgress::Of(*card) : session::TaskProgress();
  if (card) attempt.Start(s);
  PrintDiagnostics(diagnostics);
  std::unique_ptr<record::Recorder> recorder;
  if (!args.record.empty()) {
    auto store = record::OpenStore(args.record);
    if (!store.ok()) {
      std::cerr << "deimos sim: " << store.error().message << "\n";
      return 1;
    }
    auto r = record::Recorder::Start(std::move(store).value(),
                                     session::EpisodeInfoOf(s, args.task.empty() ? script_name : args.task,
                                                           std::string("deimos ") + DEIMOS_VERSION));
    if (!r.ok()) {
      std::cerr << "deimos sim: " << r.error().message << "\n";
      return 1;
    }
    recorder = std::move(r).value();
  }
  if (!args.json) {
    std::cout << "deimos sim: " << s.mapping().robot().name() << " in " << world->name << ", script " << script_name << ", "
              << args.rate << " Hz, " << Describe(args.mapping);
    if (recorder) std::cout << ", recording episode " << recorder->episode() << " into " << record::Redacted(args.record);
    std::cout << "\n" << std::flush;
  }
  const auto tick_period = std::chrono::duration<double>(1.0 / args.rate);
  auto next_tick = std::chrono::steady_clock::now();
  const auto wall_start = std::chrono::steady_clock::now();
  std::vector<double> tick_ms;
  char time_text[32];
  auto print = [&](const auto& e) {
    std::snprintf(time_text, sizeof time_text, "%9.3f", e.time);
    if (args.json) {
      std::cout << s.ToJson(e) << "\n";
    } else {
      std::cout << time_text << "  " << s.Describe(e) << "\n";
    }
  };
  session::ScriptCommander commander(*op);
  session::Run(s, commander, recorder.get(), [&](const session::Session& done, const session::Command&) {
    tick_ms.push_back((done.last_mapping_seconds() + done.last_world_seconds()) * 1e3);
    if (args.realtime) {
      next_tick += std::chrono::duration_cast<std::chrono::steady_clock::duration>(tick_period);
      std::this_thread::sleep_until(next_tick);
    }
    for (const auto& e : done.body().events) print(e);
    for (const auto& e : done.world().events()) print(e);
    if (card && attempt.Update(done)) {
      if (args.json) {
        std::cout << Json{{"time", done.world().time()}, {"event", "task_done"}, {"task", card->name}}.dump() << "\n";
      } else {
        std::printf("%9.3f  task_done  %s\n", done.world().time(), card->name.c_str());
      }
    }
  });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (recorder) {
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    if (Status st = recorder->Finish(now); !st.ok()) {
      std::cerr << "deimos sim: recording: " << st.error().message << "\n";
      return 1;
    }
  }
  std::vector<double> sorted = tick_ms;
  std::sort(sorted.begin(), sorted.end());
  auto percentile = [&](double p) {
    return sorted.empty() ? 0.0 : sorted[std::min(sorted.size() - 1, static_cast<size_t>(p * sorted.size()))];
  };
  Json objects = Json::array();
  const sim::WorldState& w = s.world();
  for (int o = 0; o < s.sim_model().num_objects(); ++o) {
    const RigidTransform X = w.ObjectPose(o);
    const auto [furniture, on_object] = w.support(o);
    const std::string on = on_object >= 0 ? world->objects[on_object].name
                           : furniture >= 0 ? world->furniture->link(furniture).name
                                            : std::string();
    const double tilt = std::acos(std::clamp((X.linear() * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0));
    objects.push_back({{"name", world->objects[o].name},
                       {"xyz", {X.translation().x(), X.translation().y(), X.translation().z()}},
                       {"tilt", tilt},
                       {"on", on},
                       {"held_by", w.holder(o) >= 0 ? s.sim_model().gripper(w.holder(o)).name : std::string()}});
  }
  Json furniture = Json::object();
  std::vector<double> furniture_q;
  w.FurnitureConfiguration(furniture_q);
  for (size_t k = 0; k < furniture_q.size(); ++k) furniture[world->furniture->dofs()[k].name] = furniture_q[k];
  // The card's verdict at the end, per place and goal, with the first condition that fails.
  Json task = nullptr;
  if (card) {
    Json verdicts = Json::array();
    for (const sim::Placement& p : world->task ? world->task->places : std::vector<sim::Placement>{}) {
      if (std::find(card->objects.begin(), card->objects.end(), p.object) == card->objects.end()) continue;
      const session::PlacementVerdict v = session::JudgePlacement(s, p);
      verdicts.push_back({{"object", v.object}, {"placed", v.placed}, {"reason", v.reason}, {"distance", v.distance}});
    }
    for (const session::LinkPlace& p : card->places) {
      const session::PlacementVerdict v = session::JudgePlacement(s, p);
      verdicts.push_back({{"object", v.object}, {"on", p.link}, {"placed", v.placed}, {"reason", v.reason}, {"distance", v.distance}});
    }
    // The joint goals as last judged (they follow the places in the attempt's list).
    Json goals = Json::array();
    const size_t first_goal = attempt.placed().size() - card->joints.size();
    for (size_t k = 0; k < card->joints.size() && first_goal + k < attempt.placed().size(); ++k) {
      goals.push_back({{"joint", card->joints[k].joint}, {"reached", static_cast<bool>(attempt.placed()[first_goal + k])},
                       {"at", s.world().JointPosition(card->joints[k].joint)}});
    }
    task = {{"name", card->name}, {"done", attempt.done()}, {"seconds", attempt.elapsed(s)}, {"places", verdicts}, {"goals", goals},
            {"score", Json::parse(attempt.ScoreJson(s))}};
  }
  const std::vector<std::string> warnings = w.Warnings();
  if (args.json) {
    Json summary = {{"summary",
                     {{"ticks", s.ticks()},
                      {"warnings", warnings},
                      {"simulated_s", w.time()},
                      {"wall_s", wall},
                      {"tick_p50_ms", percentile(0.5)},
                      {"tick_p99_ms", percentile(0.99)},
                      {"objects", objects},
                      {"furniture", furniture},
                      {"task", task}}}};
    std::cout << summary.dump() << "\n";
    return 0;
  }
  std::printf("done: %.2f s simulated in %.2f s (%d ticks, tick p50 %.3f ms, p99 %.3f ms)\n", w.time(), wall, s.ticks(),
              percentile(0.5), percentile(0.99));
  for (const std::string& warning : warnings) std::printf("  MuJoCo warned: %s\n", warning.c_str());
  for (const auto& o : objects) {
    const auto& p = o["xyz"];
    std::printf("  %-8s at (%.3f, %.3f, %.3f), tilted %.1f deg, %s\n", o["name"].get<std::string>().c_str(), p[0].get<double>(),
                p[1].get<double>(), p[2].get<double>(), o["tilt"].get<double>() * 180 / M_PI,
                !o["held_by"].get<std::string>().empty() ? ("held by the " + o["held_by"].get<std::string>() + " gripper").c_str()
                : !o["on"].get<std::string>().empty()   ? ("on " + o["on"].get<std::string>()).c_str()
                                                         : "on nothing");
  }
  for (auto it = furniture.begin(); it != furniture.end(); ++it) std::printf("  %-8s at %.3f\n", it.key().c_str(), it.value().get<double>());
  if (card) {
    std::printf("task %s: %s", card->name.c_str(), attempt.done() ? "done" : "not done");
    if (attempt.done()) std::printf(" in %.2f s", attempt.elapsed(s));
    std::printf("\n");
    for (const Json& v : task["places"]) {
      std::printf("  %-8s %s%s\n", v["object"].get<std::string>().c_str(), v["placed"].get<bool>() ? "placed" : "not placed: ",
                  v["reason"].get<std::string>().c_str());
    }
    for (const Json& g : task["goals"]) {
      std::printf("  %-8s %s at %.3f\n", g["joint"].get<std::string>().c_str(), g["reached"].get<bool>() ? "reached" : "not reached",
                  g["at"].get<double>());
    }
  }
  return 0;
}

}  // namespace

void AddSimCommand(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* cmd = app.add_subcommand("sim", "Run a scripted operator inside the robot in a world, headless, and print the events");
  cmd->add_option("--world", args->world, "world file (.json, docs/worlds.md) or a furniture URDF (default: the project's kitchen)");
  cmd->add_option("--robot", args->robot, "robot URDF (default: the project's PR2)");
  cmd->add_option("--profile", args->profile, "robot profile (default: profiles/pr2.json)");
  cmd->add_option("--script", args->script, "operator script (docs/scripts.md); without one the person stands still");
  cmd->add_option("--duration", args->duration, "seconds to run after the script (or alone)");
  cmd->add_option("--rate", args->rate, "ticks per second (default 90)");
  cmd->add_option("--package-path", args->package_path, "folders holding ROS packages, for package:// URIs (repeatable)");
  cmd->add_option("--mjcf", args->mjcf, "also write the generated MuJoCo model (MJCF) to this file");
  cmd->add_option("--record", args->record, "record the episode into this SQLite file or postgresql://... database (docs/recording.md)");
  cmd->add_option("--task", args->task, "the episode's task label (default: the script's name)");
  cmd->add_option("--task-card", args->task_card, "judge the run against this task card (worlds/*/tasks/*.json), as the task game does");
  cmd->add_flag("--realtime", args->realtime, "tick at the real rate instead of as fast as possible");
  AddMappingArgs(*cmd, args->mapping);
  cmd->add_flag("--json", args->json, "one JSON object per event, then a summary (fields in docs/cli.md)");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
