// deimos demos generate, deimos learn, deimos act: demonstrations from the scripted person, a
// skill model learned from episodes, the robot doing the task alone.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>

#include "cli_common.h"
#include "deimos/act/executor.h"
#include "deimos/act/world_evaluation.h"
#include "deimos/learn/learner.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/demonstrations.h"
#include "deimos/session/recording.h"
#include "learn_common.h"

namespace deimos::app {

namespace fs = std::filesystem;

Result<Loaded> LoadAll(const ModelArgs& args) {
  const fs::path data = DataDir();
  Loaded l;
  l.world_path = args.world.empty() ? data / "worlds/kitchen/kitchen.json" : args.world;
  l.robot_path = args.robot.empty() ? data / "robots/pr2/pr2.urdf" : args.robot;
  l.profile_path = args.profile.empty() ? data / "profiles/pr2.json" : args.profile;
  Diagnostics diagnostics;
  auto session = session::Session::Load(l.robot_path, l.profile_path, l.world_path, args.package_path, diagnostics);
  // What the loaders repaired or left out (a mesh not found leaves its link without collisions:
  // the robot would pass through furniture without a word), said before anything runs.
  if (!diagnostics.empty()) std::cerr << diagnostics.Format();
  if (!session.ok()) return session.error();
  l.robot = (*session)->shared_robot();
  l.profile = (*session)->mapping().profile();
  l.world = (*session)->sim_model().world();
  l.package_path = args.package_path;
  if (!l.world.task) return InvalidInput(l.world_path.string() + ": the world has no task (docs/worlds.md)");
  return l;
}

learn::LearnOptions LearnOptionsFor(const Loaded& l) {
  learn::LearnOptions o = act::LearnOptionsIn(l.robot, l.profile, l.world);
  o.package_path = l.package_path;
  return o;
}

void AddModelArgs(CLI::App& cmd, ModelArgs& args) {
  cmd.add_option("--world", args.world, "world file (default: the project's kitchen)");
  cmd.add_option("--robot", args.robot, "robot URDF (default: the project's PR2)");
  cmd.add_option("--profile", args.profile, "robot profile (default: profiles/pr2.json)");
  cmd.add_option("--package-path", args.package_path, "directories that hold ROS packages");
}

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

Json TrialJson(const act::Trial& t) {
  Json objects = Json::array();
  for (const ObjectOutcome& o : t.objects) {
    objects.push_back({{"object", o.object}, {"success", o.success}, {"stage", o.stage}, {"reason", o.reason},
                       {"fetch_candidates", o.fetch_candidates}, {"deliver_candidates", o.deliver_candidates},
                       {"ik_calls", o.ik_calls}, {"plan_seconds", o.plan_seconds}, {"sim_seconds", o.sim_seconds},
                       {"wall_seconds", o.wall_seconds}, {"distance", o.distance}, {"tilt", o.tilt},
                       {"end", {o.end.x(), o.end.y(), o.end.z()}}});
  }
  return {{"type", "trial"}, {"seed", t.seed}, {"full", t.full}, {"objects", objects}, {"sim_seconds", t.sim_seconds},
          {"wall_seconds", t.wall_seconds}, {"slept", t.slept}, {"collisions", t.collisions}, {"collision_checks", t.collision_checks},
          {"episode", t.episode}};
}

namespace {

struct DemosArgs {
  ModelArgs model;
  std::string objects, db;
  int per_object = 10;
  std::uint64_t seed = 1;
  bool hands_only = false;
  std::string task;
};

int RunDemos(const DemosArgs& a) {
  auto l = LoadAll(a.model);
  if (!l.ok()) {
    std::cerr << "deimos demos generate: " << l.error().message << "\n";
    return 1;
  }
  session::DemoOptions o;
  o.objects = SplitList(a.objects);
  o.per_object = a.per_object;
  o.seed = a.seed;
  o.hands_only = a.hands_only;
  o.task = a.task;
  auto demos = session::GenerateDemos(l->robot, l->profile, l->world, a.db, o, [](int done, int total) {
    std::fprintf(stderr, "\r  %d/%d episodes", done, total);
  });
  std::fprintf(stderr, "\n");
  if (!demos.ok()) {
    std::cerr << "deimos demos generate: " << demos.error().message << "\n";
    return 1;
  }
  int placed = 0, corrections = 0, round = 0, detached = 0, short_of = 0;
  for (const session::DemoEpisode& e : *demos) {
    placed += e.placed;
    corrections += e.corrections;
    round += e.walks_round > 0;
    detached += e.released_detached;
    short_of += e.drawn_back > 0;
    char drawn[64] = "";
    if (e.drawn_back > 0) std::snprintf(drawn, sizeof drawn, "  (%.2f m short: drawn back)", e.drawn_back);
    std::printf("episode %lld  %-6s  height %.2f m  %-5s hand  %d corrections  %s%s%s%s\n", static_cast<long long>(e.id),
                e.object.c_str(), e.height, e.hand.c_str(), e.corrections, e.placed ? "placed" : "NOT placed",
                e.released_detached ? "  (let go detached)" : "", drawn, e.walks_round > 0 ? "  (walked round)" : "");
  }
  std::printf("%zu episodes into %s: %d placed on the target surface, %d corrections, %d walked round something, "
              "%d let go detached, %d put down short of the place%s\n",
              demos->size(), a.db.c_str(), placed, corrections, round, detached, short_of,
              a.hands_only ? " (hands only: the person ignores the robot)" : "");
  return 0;
}

struct LearnArgs {
  ModelArgs model;
  std::string db, task, episodes, out;
  bool hands_only = false;
  double feet_offset = 0.25;
  int per_object = 0;
  learn::OtherWorlds other_worlds = learn::OtherWorlds::kOwn;
};

int RunLearn(const LearnArgs& a) {
  auto l = LoadAll(a.model);
  if (!l.ok()) {
    std::cerr << "deimos learn: " << l.error().message << "\n";
    return 1;
  }
  auto store = record::OpenStore(a.db);
  if (!store.ok()) {
    std::cerr << "deimos learn: " << store.error().message << "\n";
    return 1;
  }
  learn::Selection sel;
  sel.task = a.task;
  for (const std::string& id : SplitList(a.episodes)) {
    try {
      sel.ids.push_back(std::stoll(id));
    } catch (const std::exception&) {
      std::cerr << "deimos learn: --episodes: '" << id << "' is not an episode id\n";
      return 2;
    }
  }
  learn::LearnOptions o = LearnOptionsFor(*l);
  o.other_worlds = a.other_worlds;
  o.hands_only = a.hands_only;
  o.hands.feet_offset = a.feet_offset;
  o.per_object = a.per_object;
  auto skills = learn::Learn(**store, sel, o);
  if (!skills.ok()) {
    std::cerr << "deimos learn: " << skills.error().message << "\n";
    return 1;
  }
  std::ofstream out(a.out);
  out << learn::ToJson(*skills) << "\n";
  if (!out) {
    std::cerr << "deimos learn: cannot write " << a.out << "\n";
    return 1;
  }
  const learn::LearnReport& r = skills->report;
  std::printf("%d episodes, %d pick-and-places: %d learned from", r.episodes, r.pick_and_places, r.accepted);
  for (const auto& [why, n] : r.rejected) std::printf(", %d left out (%s)", n, why.c_str());
  std::printf("\n");
  // Where the episodes were judged, whenever that is not only the given world.
  if (!r.episodes_left_out.empty() || r.worlds.size() > 1 || (r.worlds.size() == 1 && !r.worlds.count(l->world.name))) {
    for (const auto& [world, n] : r.worlds) {
      std::printf("  %d episodes judged in %s%s\n", n, world.c_str(),
                  world == l->world.name ? " (the given world)" : " (the world they were recorded in)");
    }
    for (const auto& [why, n] : r.episodes_left_out) std::printf("  %d episodes left out: %s\n", n, why.c_str());
  }
  for (const learn::ObjectSkill& s : skills->objects) {
    std::printf("  %-6s %zu grasps, %zu places; base at the grasp %.2f %.2f m, %.0f deg (object frame)\n",
                s.object.c_str(), s.grasps.size(), s.places.size(), s.grasp_base.mean[0], s.grasp_base.mean[1],
                s.grasp_base.mean[2] * 180 / M_PI);
  }
  std::printf("skill model written to %s\n", a.out.c_str());
  return 0;
}

struct ActArgs {
  ModelArgs model;
  std::string skills, record;
  std::uint64_t seed = 1;
  bool heuristic = false, json = false, verbose = false, no_sleep = false;
  double jitter = 0.10;
};

int RunAct(const ActArgs& a) {
  auto l = LoadAll(a.model);
  if (!l.ok()) {
    std::cerr << "deimos act: " << l.error().message << "\n";
    return 1;
  }
  auto skills = learn::LoadSkills(a.skills);
  if (!skills.ok()) {
    std::cerr << "deimos act: " << skills.error().message << "\n";
    return 1;
  }
  TrialSpec spec;
  spec.seed = a.seed;
  spec.jitter = a.jitter;
  spec.options.base_poses = a.heuristic ? act::BasePoses::kHeuristic : act::BasePoses::kSkills;
  spec.record = a.record;
  spec.sleep = !a.no_sleep;
  auto trial = RunTrial(*l, *skills, spec);
  if (!trial.ok()) {
    std::cerr << "deimos act: " << trial.error().message << "\n";
    return 1;
  }
  if (a.json) {
    std::cout << TrialJson(*trial).dump() << "\n";
  } else {
    for (const act::ActEvent& e : trial->events) {
      if (e.what == "base_rejected" && !a.verbose) continue;
      if (e.what == "collision" && !a.verbose) continue;
      std::printf("%7.2f s  %-7s %-6s %-20s %s", e.time, e.stage.c_str(), e.object.c_str(), e.what.c_str(), e.reason.c_str());
      if (e.what == "base_pose" || e.what == "base_rejected") std::printf("  (%.2f, %.2f, %.0f deg)", e.x, e.y, e.yaw * 180 / M_PI);
      std::printf("\n");
    }
    for (const ObjectOutcome& o : trial->objects) {
      std::printf("%-6s %s%s%s  (%d + %d base candidates)\n", o.object.c_str(), o.success ? "success" : "FAILED",
                  o.success ? "" : ": ", o.success ? "" : (o.stage + " / " + o.reason).c_str(), o.fetch_candidates,
                  o.deliver_candidates);
    }
    std::printf("%s in %.1f s simulated (%.0f %% of it asleep), %.1f s wall%s\n", trial->full ? "task done" : "task NOT done",
                trial->sim_seconds, 100 * trial->slept, trial->wall_seconds, trial->episode > 0 ? (", episode " + std::to_string(trial->episode)).c_str() : "");
  }
  return trial->full ? 0 : 3;
}

}  // namespace

void AddLearnCommands(CLI::App& app) {
  auto* demos = app.add_subcommand("demos", "demonstration sets made by the scripted person");
  demos->require_subcommand(1);
  auto* gen = demos->add_subcommand("generate", "record pick-and-place episodes of the scripted person with human variety");
  auto da = std::make_shared<DemosArgs>();
  AddModelArgs(*gen, da->model);
  gen->add_option("--objects", da->objects, "comma-separated objects (default: the task's)");
  gen->add_option("--per-object", da->per_object, "episodes per object")->check(CLI::Range(1, 100000));
  gen->add_option("--seed", da->seed, "seed of the people and the spawn poses");
  gen->add_option("--db", da->db, "episode store: SQLite file or postgresql:// URL")->required();
  gen->add_flag("--hands-only", da->hands_only, "the person ignores the robot (what a hands-only VR system records)");
  gen->add_option("--task", da->task, "task label of the episodes (default: the world task's name)");
  gen->callback([da] { throw ExitCode{RunDemos(*da)}; });

  auto* learn = app.add_subcommand("learn", "learn a skill model from recorded episodes");
  auto la = std::make_shared<LearnArgs>();
  AddModelArgs(*learn, la->model);
  learn->add_option("--db", la->db, "episode store")->required();
  learn->add_option("--task", la->task, "only episodes with this task label");
  learn->add_option("--episodes", la->episodes, "comma-separated episode ids");
  learn->add_flag("--hands-only", la->hands_only, "learn from the person's head and hands (the reference's way)");
  learn->add_option("--feet-offset", la->feet_offset, "hands-only: m from the eyes back to where the base stands");
  learn->add_option("--per-object", la->per_object, "at most this many pick-and-places per object (0: all)");
  const std::map<std::string, learn::OtherWorlds> other_worlds{
      {"own", learn::OtherWorlds::kOwn}, {"given", learn::OtherWorlds::kGiven}, {"leave-out", learn::OtherWorlds::kLeaveOut}};
  learn->add_option("--other-worlds", la->other_worlds,
                    "episodes recorded in another world than --world: judged in their own (own, the default), in the given "
                    "world (given), or left out (leave-out)")
      ->transform(CLI::CheckedTransformer(other_worlds));
  learn->add_option("-o,--output", la->out, "skill model file (JSON)")->required();
  learn->callback([la] { throw ExitCode{RunLearn(*la)}; });

  auto* act = app.add_subcommand("act", "the robot does the world's task alone with a skill model, headless");
  auto aa = std::make_shared<ActArgs>();
  AddModelArgs(*act, aa->model);
  act->add_option("--skills", aa->skills, "skill model (deimos learn)")->required();
  act->add_option("--seed", aa->seed, "seed of the objects' poses and the planners");
  act->add_option("--jitter", aa->jitter, "m the objects move from their spawn poses (0: as the world says)");
  act->add_option("--record", aa->record, "record the run into this episode store");
  act->add_flag("--heuristic", aa->heuristic, "base poses from a heuristic sampler instead of the skill model");
  act->add_flag("--json", aa->json, "one JSON object: the trial");
  act->add_flag("-v,--verbose", aa->verbose, "also every rejected base pose and every collision");
  act->add_flag("--no-sleep", aa->no_sleep, "step the physics in every tick, also when nothing can happen in it");
  act->callback([aa] { throw ExitCode{RunAct(*aa)}; });
}

}  // namespace deimos::app
