#include "deimos/act/condition_evaluation.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

#include "deimos/act/world_evaluation.h"
#include "deimos/record/store.h"

namespace deimos::act {

namespace fs = std::filesystem;

void ParallelFor(int count, int threads, const std::function<void(int)>& job) {
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, std::min(threads, count)); ++t) {
    pool.emplace_back([&] {
      for (int i; (i = next++) < count;) job(i);
    });
  }
  for (std::thread& t : pool) t.join();
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::vector<ConditionTrial> RunConditions(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                          const std::vector<TrialCondition>& conditions, const std::vector<int>& which,
                                          const ConditionSpec& spec, const std::string& label) {
  struct Item {
    int condition, seed, run;
  };
  std::vector<Item> items;
  for (int c : which)
    for (int s = 0; s < spec.seeds; ++s)
      for (int r = 0; r < spec.runs; ++r) items.push_back({c, s, r});
  std::vector<ConditionTrial> results(items.size());
  std::atomic<int> done{0};
  std::mutex progress;
  const int jobs = spec.jobs > 0 ? spec.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ParallelFor(static_cast<int>(items.size()), jobs, [&](int i) {
    const Item& it = items[i];
    const TrialCondition& c = conditions[it.condition];
    TrialSpec t;
    t.seed = (spec.seed_base + it.seed + 1) * 100000 + it.run;
    t.options.base_poses = c.base_poses;
    t.sleep = spec.sleep;
    auto trial = RunTrial(robot, profile, *c.world, c.skills[it.seed], t);
    results[i].condition = it.condition;
    results[i].seed = it.seed;
    if (trial.ok()) {
      results[i].trial = std::move(trial).value();
    } else {
      results[i].error = trial.error().message;
    }
    const int n = ++done;
    std::lock_guard<std::mutex> lock(progress);
    if (spec.progress) spec.progress(label, n, static_cast<int>(items.size()));
  });
  return results;
}

ConditionSummary Summarize(const TrialCondition& condition, int index, const std::vector<ConditionTrial>& trials) {
  ConditionSummary s;
  s.condition = condition.name;
  s.note = condition.note;
  std::vector<double> fetch, deliver, ik, plan, sim_s, wall_s;
  double sim_total = 0, wall_total = 0;
  for (const ConditionTrial& r : trials) {
    if (r.condition != index) continue;
    if (!r.error.empty()) {
      ++s.errors;
      continue;
    }
    ++s.trials;
    s.full += r.trial.full;
    s.collisions += r.trial.collisions;
    sim_total += r.trial.sim_seconds;
    wall_total += r.trial.wall_seconds;
    for (const ObjectOutcome& o : r.trial.objects) {
      auto& [k, n] = s.per_object[o.object];
      k += o.success;
      ++n;
      ++s.objects;
      s.successes += o.success;
      if (!o.success) ++s.failures[o.stage + "/" + o.reason];
      fetch.push_back(o.fetch_candidates);
      if (o.deliver_candidates > 0) deliver.push_back(o.deliver_candidates);
      ik.push_back(o.ik_calls);
      for (double p : o.plan_seconds) plan.push_back(p);
      sim_s.push_back(o.sim_seconds);
      wall_s.push_back(o.wall_seconds);
    }
  }
  s.fetch_median = Quantile(fetch, 0.5), s.fetch_p90 = Quantile(fetch, 0.9);
  s.deliver_median = Quantile(deliver, 0.5), s.deliver_p90 = Quantile(deliver, 0.9);
  s.ik_median = Quantile(ik, 0.5), s.ik_p90 = Quantile(ik, 0.9);
  s.plan_p50 = Quantile(plan, 0.5), s.plan_p99 = Quantile(plan, 0.99);
  s.plan_queries = static_cast<int>(plan.size());
  s.sim_per_object = Quantile(sim_s, 0.5), s.wall_per_object = Quantile(wall_s, 0.5);
  s.real_time_factor = wall_total > 0 ? sim_total / wall_total : 0;
  return s;
}

namespace {

// The pipeline's demonstration sets and skill models, per seed, made once and kept.
class Skills {
 public:
  Skills(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile, const sim::WorldModel& world,
         const WorldConditionsSpec& spec)
      : robot_(std::move(robot)), profile_(profile), world_(world), spec_(spec) {}

  // Per seed: skills from the embodied (or free-hands) demonstrations, `per_object` episodes
  // per object, the hands' feet `feet` m behind the eyes.
  Result<std::vector<learn::SkillModel>> Learn(bool hands, double feet, int per_object) {
    std::vector<learn::SkillModel> out;
    for (int s = 0; s < spec_.trials.seeds; ++s) {
      auto db = Demos(s, hands);
      if (!db.ok()) return db.error();
      auto store = record::OpenStore(*db);
      if (!store.ok()) return store.error();
      learn::LearnOptions o = LearnOptionsIn(robot_, profile_, world_);
      o.hands_only = hands;
      o.hands.feet_offset = feet;
      o.per_object = per_object;
      auto sk = learn::Learn(**store, {}, o);
      if (!sk.ok()) return sk.error();
      out.push_back(std::move(sk).value());
    }
    return out;
  }

 private:
  Result<std::string> Demos(int s, bool hands) {
    const fs::path db = spec_.work / ((hands ? "hands_" : "embodied_") + std::to_string(spec_.trials.seed_base + s + 1) + ".db");
    session::DemoOptions o;
    o.per_object = spec_.per_object;
    o.seed = spec_.trials.seed_base + s + 1;
    o.hands_only = hands;
    if (!fs::exists(db)) {
      std::fprintf(stderr, "  demonstrations %s, seed %llu\n", hands ? "hands-only" : "embodied",
                   static_cast<unsigned long long>(o.seed));
    }
    return RecordDemoSet(robot_, profile_, world_, db, o);
  }

  std::shared_ptr<const model::RobotModel> robot_;
  const embody::RobotProfile& profile_;
  const sim::WorldModel& world_;
  const WorldConditionsSpec& spec_;
};

}  // namespace

Result<WorldConditions> EvaluateConditions(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                                           const sim::WorldModel& world, const WorldConditionsSpec& spec) {
  const std::vector<std::string> known{"embodied", "hands-only", "heuristic", "efficiency", "rearranged"};
  for (const std::string& c : spec.conditions) {
    if (std::find(known.begin(), known.end(), c) == known.end()) {
      return InvalidInput("--conditions: unknown condition '" + c + "' (embodied, hands-only, heuristic, efficiency, rearranged)");
    }
  }
  auto wants = [&](const std::string& c) { return std::find(spec.conditions.begin(), spec.conditions.end(), c) != spec.conditions.end(); };
  if (wants("rearranged") && !spec.rearranged) return InvalidInput("the rearranged condition needs its world");
  if (wants("hands-only") && spec.feet_offsets.empty()) return InvalidInput("hands-only needs at least one feet offset");
  if (!world.task) return InvalidInput(world.name + ": the world has no task (docs/worlds.md)");
  std::error_code ec;
  fs::create_directories(spec.work, ec);
  if (ec) return Error{ErrorCode::kIo, spec.work.string() + ": cannot make the folder: " + ec.message()};
  Skills skills(robot, profile, world, spec);
  WorldConditions out;
  auto add = [&](TrialCondition c) {
    out.conditions.push_back(std::move(c));
    return static_cast<int>(out.conditions.size()) - 1;
  };
  auto embodied = skills.Learn(false, 0, spec.per_object);
  if (!embodied.ok()) return embodied.error();
  if (wants("embodied")) {
    out.main.push_back(add({"embodied", std::to_string(spec.per_object) + " episodes per object", &world, *embodied}));
  }
  if (wants("heuristic")) {
    out.main.push_back(add({"heuristic", "no episodes for base poses: facing the edge, just clear of it (grasps from the embodied skills)",
                            &world, *embodied, BasePoses::kHeuristic}));
  }
  if (wants("efficiency")) {
    for (int k : {1, 3, 5}) {
      auto few = skills.Learn(false, 0, k);
      if (!few.ok()) return few.error();
      out.main.push_back(add({"embodied-" + std::to_string(k), std::to_string(k) + " episodes per object", &world, *few}));
    }
  }
  if (wants("rearranged")) {
    out.main.push_back(add({"rearranged", "skills from the original kitchen, run in " + spec.rearranged->name, spec.rearranged, *embodied}));
  }
  if (wants("hands-only")) {
    // The feet offset swept on a few runs of the first seed, then the best on every run.
    std::vector<int> sweep;
    for (double f : spec.feet_offsets) {
      auto hands = skills.Learn(true, f, spec.per_object);
      if (!hands.ok()) return hands.error();
      char name[64];
      std::snprintf(name, sizeof name, "hands-only sweep %.2f m", f);
      sweep.push_back(add({name, "feet offset sweep", &world, *hands}));
    }
    ConditionSpec one = spec.trials;
    one.seeds = 1;
    one.runs = spec.sweep_runs;
    const std::vector<ConditionTrial> swept = RunConditions(robot, profile, out.conditions, sweep, one, "feet-offset sweep");
    int best = 0;
    for (size_t i = 0; i < sweep.size(); ++i) {
      out.sweep.push_back({spec.feet_offsets[i], Summarize(out.conditions[sweep[i]], sweep[i], swept)});
      const auto rate = [](const ConditionSummary& s) { return s.objects ? double(s.successes) / s.objects : 0.0; };
      if (rate(out.sweep.back().summary) > rate(out.sweep[best].summary)) best = static_cast<int>(i);
    }
    if (spec.swept) spec.swept(out.sweep);
    char note[96];
    std::snprintf(note, sizeof note, "free hands, feet %.2f m behind the eyes (best of the sweep)", spec.feet_offsets[best]);
    TrialCondition h = out.conditions[sweep[best]];
    h.name = "hands-only";
    h.note = note;
    out.main.push_back(add(std::move(h)));
  }
  for (int c : out.main) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<ConditionTrial> trials = RunConditions(robot, profile, out.conditions, {c}, spec.trials, out.conditions[c].name);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.summaries.push_back(Summarize(out.conditions[c], c, trials));
    out.summaries.back().wall = wall;
    if (spec.done) spec.done(out.summaries.back(), trials);
    out.trials.insert(out.trials.end(), std::make_move_iterator(trials.begin()), std::make_move_iterator(trials.end()));
  }
  return out;
}

}  // namespace deimos::act
