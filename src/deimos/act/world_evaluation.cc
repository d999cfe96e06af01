#include "deimos/act/world_evaluation.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include "deimos/act/condition_evaluation.h"
#include "deimos/record/store.h"

namespace deimos::act {

namespace fs = std::filesystem;

learn::RobotKinematics KinematicsOf(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile) {
  learn::RobotKinematics k;
  k.robot = robot;
  k.torso_dof = profile.torso_dof;
  for (const embody::ArmProfile& a : profile.arms) k.arms.push_back({a.name, robot->FindLink(a.tip).value_or(-1), a.X_TC, a.hand});
  return k;
}

learn::LearnOptions LearnOptionsIn(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                   const sim::WorldModel& world) {
  learn::LearnOptions o;
  o.task = *world.task;
  o.X_WS = world.X_WB_start;
  o.world_name = world.name;
  o.world_hash = world.content_hash;
  o.kinematics = KinematicsOf(std::move(robot), profile);
  return o;
}

Result<std::string> RecordDemoSet(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                  const sim::WorldModel& world, const fs::path& db, const session::DemoOptions& options) {
  if (fs::exists(db)) return db.string();
  fs::path part = db;
  part += ".part";
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(part.string() + suffix, ec);
  auto made = session::GenerateDemos(std::move(robot), profile, world, part.string(), options);
  if (!made.ok()) return made.error();
  fs::rename(part, db, ec);
  if (ec) return Error{ErrorCode::kIo, "cannot rename " + part.string() + " to " + db.string() + ": " + ec.message()};
  return db.string();
}

double Median(std::vector<int> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

namespace {

// One world's demonstration set of seed `seed`: recorded once into the world's own folder (its
// name and content hash: a world edited since gets a new set), then reused.
Result<std::string> DemoSet(const std::shared_ptr<const model::RobotModel>& robot, const embody::RobotProfile& profile,
                            const EvalWorld& w, std::uint64_t seed, const WorldEvalSpec& spec) {
  const fs::path dir = spec.work / (w.name + "_" + w.world.content_hash);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Error{ErrorCode::kIo, dir.string() + ": cannot make the folder: " + ec.message()};
  session::DemoOptions o;
  o.per_object = spec.per_object;
  o.seed = seed;
  auto db = RecordDemoSet(robot, profile, w.world, dir / ("embodied_" + std::to_string(seed) + ".db"), o);
  if (!db.ok()) return Error{db.error().code, w.name + ": " + db.error().message};
  return db;
}

Result<learn::SkillModel> LearnIn(const std::shared_ptr<const model::RobotModel>& robot, const embody::RobotProfile& profile,
                                  const EvalWorld& w, const std::string& db) {
  auto store = record::OpenStore(db);
  if (!store.ok()) return store.error();
  auto skills = learn::Learn(**store, {}, LearnOptionsIn(robot, profile, w.world));
  if (!skills.ok()) return Error{skills.error().code, w.name + ": " + skills.error().message};
  return skills;
}

}  // namespace

Result<WorldEvaluation> EvaluateWorlds(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                       const std::vector<EvalWorld>& worlds, const WorldEvalSpec& spec) {
  for (const std::string& c : spec.conditions) {
    if (c != "embodied" && c != "transfer" && c != "heuristic") {
      return InvalidInput("--conditions: '" + c + "' is not a condition across worlds (embodied, transfer, heuristic)");
    }
  }
  if (worlds.empty()) return InvalidInput("no world to evaluate");
  for (const EvalWorld& w : worlds) {
    if (!w.world.task) return InvalidInput(w.name + ": the world has no task (docs/worlds.md)");
  }
  const int threads = spec.jobs > 0 ? spec.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Demonstrations and skills, world by world and seed by seed, on the threads.
  const int n_worlds = static_cast<int>(worlds.size());
  std::vector<learn::SkillModel> skills(static_cast<size_t>(n_worlds) * spec.seeds);
  std::vector<std::string> errors(skills.size());
  std::atomic<int> made{0};
  std::mutex progress;
  ParallelFor(static_cast<int>(skills.size()), threads, [&](int i) {
    const EvalWorld& w = worlds[i / spec.seeds];
    const std::uint64_t seed = spec.seed_base + i % spec.seeds + 1;
    auto db = DemoSet(robot, profile, w, seed, spec);
    auto sk = db.ok() ? LearnIn(robot, profile, w, *db) : Result<learn::SkillModel>(db.error());
    if (sk.ok()) skills[i] = std::move(sk).value();
    else errors[i] = sk.error().message;
    const int n = ++made;
    std::lock_guard<std::mutex> lock(progress);
    if (spec.progress) spec.progress("demonstrations", n, static_cast<int>(skills.size()));
  });
  for (const std::string& e : errors) {
    if (!e.empty()) return InvalidInput(e);
  }
  WorldEvaluation out;
  for (int w = 0; w < n_worlds; ++w) {
    DemoResult d;
    d.world = worlds[w].name;
    for (int s = 0; s < spec.seeds; ++s) {
      const learn::LearnReport& r = skills[w * spec.seeds + s].report;
      // An episode in which the person grasped nothing (a knock sent the object off) is one of
      // its pick-and-places too, not placed.
      const auto nothing = r.episodes_left_out.find(learn::kNothingGrasped);
      const int empty = nothing == r.episodes_left_out.end() ? 0 : nothing->second;
      if (empty > 0) d.left_out[learn::kNothingGrasped] += empty;
      d.episodes += r.pick_and_places + empty;
      d.learned += r.accepted;
      d.placed += r.accepted;
      for (const auto& [why, n] : r.rejected) {
        d.left_out[why] += n;
        // Put on its place all the same: only how it got there (or the per-object limit) left it out.
        if (why == "released detached" || why == "beyond the per-object limit") d.placed += n;
      }
    }
    out.demos.push_back(d);
  }
  // The trials: every (world, condition, seed, run), the same trial seeds in every world.
  struct Item {
    int world, condition, seed, run;
  };
  std::vector<Item> items;
  for (int w = 0; w < n_worlds; ++w) {
    for (int c = 0; c < static_cast<int>(spec.conditions.size()); ++c) {
      if (spec.conditions[c] == "transfer" && w == 0) continue;  // the source world itself
      for (int s = 0; s < spec.seeds; ++s)
        for (int r = 0; r < spec.runs; ++r) items.push_back({w, c, s, r});
    }
  }
  std::vector<Result<Trial>> trials(items.size(), InvalidInput("not run"));
  std::atomic<int> done{0};
  ParallelFor(static_cast<int>(items.size()), threads, [&](int i) {
    const Item& it = items[i];
    const std::string& condition = spec.conditions[it.condition];
    TrialSpec t;
    t.seed = (spec.seed_base + it.seed + 1) * 100000 + it.run;
    t.sleep = spec.sleep;
    if (condition == "heuristic") t.options.base_poses = BasePoses::kHeuristic;
    const learn::SkillModel& sk = skills[(condition == "transfer" ? 0 : it.world) * spec.seeds + it.seed];
    trials[i] = RunTrial(robot, profile, worlds[it.world].world, sk, t);
    const int n = ++done;
    std::lock_guard<std::mutex> lock(progress);
    if (spec.progress) spec.progress("trials", n, static_cast<int>(items.size()));
  });
  // Summed world by world, condition by condition, in the items' order.
  for (size_t i = 0; i < items.size(); ++i) {
    const Item& it = items[i];
    const std::string& world = worlds[it.world].name, &condition = spec.conditions[it.condition];
    if (out.results.empty() || out.results.back().world != world || out.results.back().condition != condition) {
      out.results.push_back({});
      out.results.back().world = world;
      out.results.back().condition = condition;
    }
    ConditionResult& r = out.results.back();
    ++r.runs;
    if (!trials[i].ok()) {
      ++r.errors;
      ++r.failures["error/" + trials[i].error().message];
      continue;
    }
    const Trial& t = *trials[i];
    r.full += t.full;
    r.sim_seconds += t.sim_seconds;
    r.wall_seconds += t.wall_seconds;
    for (const ObjectOutcome& o : t.objects) {
      ++r.objects;
      r.successes += o.success;
      auto& [k, n] = r.per_object[o.object];
      k += o.success;
      ++n;
      if (!o.success) ++r.failures[o.stage + "/" + o.reason];
      r.fetch_candidates.push_back(o.fetch_candidates);
      r.deliver_candidates.push_back(o.deliver_candidates);
      r.ends.push_back(o.end);
    }
    for (const TriedPose& p : t.tried) {
      if (r.tried.size() < ConditionResult::kMaxTried) r.tried.push_back(p);
    }
  }
  return out;
}

}  // namespace deimos::act
