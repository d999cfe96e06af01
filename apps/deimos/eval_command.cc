// deimos eval: the robot alone, many trials per condition on the same seeds, success rates with
// 95 % Wilson intervals, failures by stage and reason, base candidates, planning time.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <chrono>
#include <optional>
#include <unistd.h>

#include "deimos/act/world_evaluation.h"
#include "deimos/record/store.h"
#include "deimos/session/demonstrations.h"
#include "bench_common.h"
#include "eval_report.h"
#include "learn_common.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

struct EvalArgs {
  ModelArgs model;
  fs::path rearranged;
  std::string conditions = "embodied,hands-only,heuristic,efficiency,rearranged";
  int runs = 50, seeds = 3, jobs = 0, per_object = 10;
  std::uint64_t seed_base = 0;
  std::string work;  // where demonstration sets go
  std::string report;
  bool json = false, no_sleep = false;
  std::string feet_offsets = "0,0.15,0.25,0.35";
  int sweep_runs = 20;
  std::vector<fs::path> worlds;  // --worlds, --kitchens: the evaluation across worlds
  int kitchens = 0;
  bool conditions_given = false;
};

struct Condition {
  std::string name, note;
  const Loaded* world = nullptr;
  std::vector<learn::SkillModel> skills;  // per seed
  act::BasePoses base_poses = act::BasePoses::kSkills;
};

struct Result1 {
  int condition = 0, seed = 0;
  act::Trial trial;
  std::string error;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

// Runs every (condition, seed, run) on `jobs` threads; the same trial seeds for every condition.
std::vector<Result1> RunAll(const std::vector<Condition>& conditions, const std::vector<int>& which, const EvalArgs& a,
                            int runs, const std::string& label) {
  struct Item {
    int condition, seed, run;
  };
  std::vector<Item> items;
  for (int c : which)
    for (int s = 0; s < a.seeds; ++s)
      for (int r = 0; r < runs; ++r) items.push_back({c, s, r});
  std::vector<Result1> results(items.size());
  std::atomic<size_t> next{0}, done{0};
  std::mutex print;
  const int jobs = a.jobs > 0 ? a.jobs : std::max(1u, std::thread::hardware_concurrency());
  auto worker = [&] {
    for (size_t i; (i = next++) < items.size();) {
      const Item& it = items[i];
      const Condition& c = conditions[it.condition];
      act::TrialSpec spec;
      spec.seed = (a.seed_base + it.seed + 1) * 100000 + it.run;
      spec.options.base_poses = c.base_poses;
      spec.sleep = !a.no_sleep;
      auto t = act::RunTrial(c.world->robot, c.world->profile, c.world->world, c.skills[it.seed], spec);
      results[i].condition = it.condition;
      results[i].seed = it.seed;
      if (t.ok()) {
        results[i].trial = std::move(t).value();
      } else {
        results[i].error = t.error().message;
      }
      const size_t n = ++done;
      std::lock_guard<std::mutex> lock(print);
      const int width = 40, filled = static_cast<int>(width * n / items.size());
      std::fprintf(stderr, "\r  %-22s [%s%s] %zu/%zu", label.c_str(), std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), n, items.size());
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  std::fprintf(stderr, "\n");
  return results;
}

}  // namespace

Json RateJson(int success, int trials) {
  const auto [lo, hi] = act::Wilson(success, trials);
  return {{"success", success}, {"trials", trials}, {"rate", trials ? double(success) / trials : 0.0}, {"wilson95", {lo, hi}}};
}

namespace {

Json Summary(const Condition& c, const std::vector<Result1>& results, int index, double wall, int jobs) {
  std::map<std::string, std::pair<int, int>> per_object;  // object -> (successes, trials)
  std::map<std::string, int> failures;                    // "stage/reason" -> count
  std::vector<double> fetch, deliver, ik, plan, sim_s, wall_s;
  int full = 0, trials = 0, errors = 0, collisions = 0;
  double sim_total = 0, wall_total = 0;
  for (const Result1& r : results) {
    if (r.condition != index) continue;
    if (!r.error.empty()) {
      ++errors;
      continue;
    }
    ++trials;
    full += r.trial.full;
    collisions += r.trial.collisions;
    sim_total += r.trial.sim_seconds;
    wall_total += r.trial.wall_seconds;
    for (const ObjectOutcome& o : r.trial.objects) {
      auto& po = per_object[o.object];
      po.first += o.success;
      ++po.second;
      if (!o.success) ++failures[o.stage + "/" + o.reason];
      fetch.push_back(o.fetch_candidates);
      if (o.deliver_candidates > 0) deliver.push_back(o.deliver_candidates);
      ik.push_back(o.ik_calls);
      for (double p : o.plan_seconds) plan.push_back(p);
      sim_s.push_back(o.sim_seconds);
      wall_s.push_back(o.wall_seconds);
    }
  }
  int ok = 0, n = 0;
  Json objects = Json::object();
  for (const auto& [name, po] : per_object) {
    ok += po.first;
    n += po.second;
    objects[name] = RateJson(po.first, po.second);
  }
  Json fail = Json::object();
  for (const auto& [k, v] : failures) fail[k] = v;
  return {{"type", "condition"},
          {"condition", c.name},
          {"note", c.note},
          {"trials", trials},
          {"errors", errors},
          {"per_object", RateJson(ok, n)},
          {"full_runs", RateJson(full, trials)},
          {"objects", objects},
          {"failures", fail},
          {"base_candidates_fetch", {{"median", Quantile(fetch, 0.5)}, {"p90", Quantile(fetch, 0.9)}}},
          {"base_candidates_deliver", {{"median", Quantile(deliver, 0.5)}, {"p90", Quantile(deliver, 0.9)}}},
          {"ik_calls_per_object", {{"median", Quantile(ik, 0.5)}, {"p90", Quantile(ik, 0.9)}}},
          {"planning_ms", {{"p50", 1000 * Quantile(plan, 0.5)}, {"p99", 1000 * Quantile(plan, 0.99)}, {"queries", plan.size()}}},
          {"sim_seconds_per_object", Quantile(sim_s, 0.5)},
          {"wall_seconds_per_object", Quantile(wall_s, 0.5)},
          {"real_time_factor", wall_total > 0 ? sim_total / wall_total : 0},
          {"trials_per_minute", wall > 0 ? 60.0 * trials / wall : 0},
          {"jobs", jobs},
          {"collisions", collisions}};
}

void PrintSummary(const Json& j) {
  auto pct = [](const Json& x) { return 100.0 * x["rate"].get<double>(); };
  const Json& po = j["per_object"];
  const Json& fr = j["full_runs"];
  std::printf("%-26s per object %5.1f %% [%4.1f, %5.1f] (%d/%d)   full runs %5.1f %% [%4.1f, %5.1f] (%d/%d)\n",
              j["condition"].get<std::string>().c_str(), pct(po), 100 * po["wilson95"][0].get<double>(),
              100 * po["wilson95"][1].get<double>(), po["success"].get<int>(), po["trials"].get<int>(), pct(fr),
              100 * fr["wilson95"][0].get<double>(), 100 * fr["wilson95"][1].get<double>(), fr["success"].get<int>(),
              fr["trials"].get<int>());
  std::printf("%-26s base candidates fetch median %.0f p90 %.0f, deliver median %.0f p90 %.0f; IK calls/object %.0f; "
              "planning p50 %.1f ms p99 %.1f ms; %.1f s simulated/object, %.0fx real time, %.1f trials/min\n",
              "", j["base_candidates_fetch"]["median"].get<double>(), j["base_candidates_fetch"]["p90"].get<double>(),
              j["base_candidates_deliver"]["median"].get<double>(), j["base_candidates_deliver"]["p90"].get<double>(),
              j["ik_calls_per_object"]["median"].get<double>(), j["planning_ms"]["p50"].get<double>(),
              j["planning_ms"]["p99"].get<double>(), j["sim_seconds_per_object"].get<double>(),
              j["real_time_factor"].get<double>(), j["trials_per_minute"].get<double>());
  for (auto& [k, v] : j["failures"].items()) std::printf("%-26s   failed %-40s %d\n", "", k.c_str(), v.get<int>());
}

// A page a person would rather look at than read: success per condition with its interval,
// failures by reason, and a top view of the kitchen (where the people stood, where the robot
// tried to stand, where the objects ended).
Status WriteReport(const std::string& path, const std::vector<Condition>& conditions, const std::vector<Json>& summaries,
                   const std::vector<Result1>& results) {
  std::ofstream out(path);
  if (!out) return Error{ErrorCode::kIo, "cannot write " + path};
  out << ReportHead("deimos eval")
      << "<h1>The robot alone: breakfast task</h1><p><small>Per object: at rest on the target surface, upright (tilt &lt; 20&deg;),"
         " within 5 cm of its place, released, grippers &ge; 0.1 m away. Bars: success rate; brackets: 95 % Wilson interval."
         "</small></p><table><tr><th>condition</th><th>per object</th><th></th><th>full runs</th><th></th>"
         "<th>base candidates (median, p90)</th><th>failures</th></tr>";
  for (const Json& j : summaries) {
    char line[512];
    std::snprintf(line, sizeof line, "<tr><td>%s<br><small>%s</small></td><td>%.1f %% <small>(%d/%d)</small></td><td>",
                  j["condition"].get<std::string>().c_str(), j["note"].get<std::string>().c_str(),
                  100 * j["per_object"]["rate"].get<double>(), j["per_object"]["success"].get<int>(),
                  j["per_object"]["trials"].get<int>());
    out << line << RateBar(j["per_object"]);
    std::snprintf(line, sizeof line, "</td><td>%.1f %% <small>(%d/%d)</small></td><td>", 100 * j["full_runs"]["rate"].get<double>(),
                  j["full_runs"]["success"].get<int>(), j["full_runs"]["trials"].get<int>());
    out << line << RateBar(j["full_runs"]);
    std::snprintf(line, sizeof line, "</td><td>fetch %.0f, %.0f; deliver %.0f, %.0f</td><td>",
                  j["base_candidates_fetch"]["median"].get<double>(), j["base_candidates_fetch"]["p90"].get<double>(),
                  j["base_candidates_deliver"]["median"].get<double>(), j["base_candidates_deliver"]["p90"].get<double>());
    out << line;
    for (auto& [k, v] : j["failures"].items()) out << k << ": " << v.get<int>() << "<br>";
    out << "</td></tr>";
  }
  out << "</table>";
  // Top view, one per world: furniture boxes, people (the skill's base poses at the default
  // spawn), the robot's tries, the objects' ends.
  std::vector<const Loaded*> worlds;
  for (const Condition& c : conditions) {
    if (std::find(worlds.begin(), worlds.end(), c.world) == worlds.end()) worlds.push_back(c.world);
  }
  for (const Loaded* w : worlds) {
    TopView v;
    v.world = &w->world;
    const sim::Task& task = *w->world.task;
    for (size_t ci = 0; ci < conditions.size(); ++ci) {
      if (conditions[ci].world != w || conditions[ci].skills.empty()) continue;
      for (const learn::ObjectSkill& s : conditions[ci].skills.front().objects) {
        const int i = w->world.FindObject(s.object);
        if (i < 0) continue;
        const RigidTransform E = learn::EdgeFrame(task.from, w->world.objects[i].X_WO_spawn.translation());
        for (const learn::GraspCandidate& g : s.grasps) v.people.push_back((E * Eigen::Vector3d(g.base[0], g.base[1], 0)).head<2>());
      }
      break;
    }
    for (const Result1& r : results) {
      if (conditions[r.condition].world != w || v.tried.size() > act::ConditionResult::kMaxTried) continue;
      v.tried.insert(v.tried.end(), r.trial.tried.begin(), r.trial.tried.end());
      for (const ObjectOutcome& o : r.trial.objects) v.ends.push_back(o.end);
    }
    out << "<h2>" << w->world.name << "</h2><p><small>grey: furniture; blue: where the people stood; green/red: where the "
           "robot stood / was rejected; black: where the objects ended; gold: their places</small></p>"
        << TopViewSvg(v);
  }
  out << "</body></html>\n";
  if (!out.flush()) return Error{ErrorCode::kIo, "cannot write " + path};
  return {};
}

int RunEval(const EvalArgs& a, std::vector<Json>* out = nullptr) {
  if (!a.worlds.empty() || a.kitchens > 0) {
    WorldsEvalArgs w;
    w.model = a.model;
    w.worlds = a.worlds;
    w.kitchens = a.kitchens;
    if (a.conditions_given) w.conditions = a.conditions;
    w.runs = a.runs, w.seeds = a.seeds, w.jobs = a.jobs, w.per_object = a.per_object, w.seed_base = a.seed_base;
    w.work = a.work, w.json = a.json, w.no_sleep = a.no_sleep, w.report = a.report;
    return RunEvalWorlds(w);
  }
  auto base = LoadAll(a.model);
  if (!base.ok()) {
    std::cerr << "deimos eval: " << base.error().message << "\n";
    return 1;
  }
  const std::vector<std::string> wanted = SplitList(a.conditions);
  auto wants = [&](const std::string& c) { return std::find(wanted.begin(), wanted.end(), c) != wanted.end(); };
  for (const std::string& c : wanted) {
    if (c != "embodied" && c != "hands-only" && c != "heuristic" && c != "efficiency" && c != "rearranged") {
      std::cerr << "deimos eval: --conditions: unknown condition '" << c
                << "' (embodied, hands-only, heuristic, efficiency, rearranged)\n";
      return 2;
    }
  }
  std::optional<Loaded> rearranged;
  if (wants("rearranged")) {
    ModelArgs m = a.model;
    m.world = a.rearranged.empty() ? DataDir() / "worlds/kitchen/kitchen_rearranged.json" : a.rearranged;
    auto r = LoadAll(m);
    if (!r.ok()) {
      std::cerr << "deimos eval: " << r.error().message << "\n";
      return 1;
    }
    rearranged = std::move(r).value();
  }
  const fs::path work = a.work.empty() ? fs::temp_directory_path() / ("deimos-eval-" + std::to_string(getpid())) : fs::path(a.work);
  fs::create_directories(work);
  // Demonstration sets: per seed, embodied and (for hands-only) free hands.
  auto demos = [&](int s, bool hands) -> Result<std::string> {
    const fs::path db = work / ((hands ? "hands_" : "embodied_") + std::to_string(a.seed_base + s + 1) + ".db");
    if (fs::exists(db)) return db.string();
    session::DemoOptions o;
    o.per_object = a.per_object;
    o.seed = a.seed_base + s + 1;
    o.hands_only = hands;
    std::fprintf(stderr, "  demonstrations %s, seed %llu\n", hands ? "hands-only" : "embodied",
                 static_cast<unsigned long long>(o.seed));
    return act::RecordDemoSet(base->robot, base->profile, base->world, db, o);
  };
  auto learn_from = [&](const std::string& db, bool hands, double feet, int per_object) -> Result<learn::SkillModel> {
    auto store = record::OpenStore(db);
    if (!store.ok()) return store.error();
    learn::LearnOptions o = LearnOptionsFor(*base);
    o.hands_only = hands;
    o.hands.feet_offset = feet;
    o.per_object = per_object;
    return learn::Learn(**store, {}, o);
  };
  std::vector<Condition> conditions;
  auto add = [&](Condition c) {
    conditions.push_back(std::move(c));
    return static_cast<int>(conditions.size()) - 1;
  };
  auto fail = [](const Error& e) {
    std::cerr << "deimos eval: " << e.message << "\n";
    return 1;
  };
  std::vector<learn::SkillModel> embodied;
  for (int s = 0; s < a.seeds; ++s) {
    auto db = demos(s, false);
    if (!db.ok()) return fail(db.error());
    auto sk = learn_from(*db, false, 0, a.per_object);
    if (!sk.ok()) return fail(sk.error());
    embodied.push_back(*sk);
  }
  std::vector<int> main_conditions;
  if (wants("embodied")) {
    main_conditions.push_back(add({"embodied", std::to_string(a.per_object) + " episodes per object", &*base, embodied}));
  }
  if (wants("heuristic")) {
    main_conditions.push_back(add({"heuristic", "no episodes for base poses: facing the edge, just clear of it (grasps from the embodied skills)",
                                   &*base, embodied, act::BasePoses::kHeuristic}));
  }
  if (wants("efficiency")) {
    for (int k : {1, 3, 5}) {
      std::vector<learn::SkillModel> few;
      for (int s = 0; s < a.seeds; ++s) {
        auto db = demos(s, false);
        if (!db.ok()) return fail(db.error());
        auto sk = learn_from(*db, false, 0, k);
        if (!sk.ok()) return fail(sk.error());
        few.push_back(*sk);
      }
      main_conditions.push_back(add({"embodied-" + std::to_string(k), std::to_string(k) + " episodes per object", &*base, few}));
    }
  }
  if (wants("rearranged")) {
    main_conditions.push_back(add({"rearranged", "skills from the original kitchen, run in " + rearranged->world_path.filename().string(),
                                   &*rearranged, embodied}));
  }
  if (wants("hands-only")) {
    // Sweep the feet offset on a few runs of the first seed, then the best on every run.
    std::vector<int> sweep;
    std::vector<double> offsets;
    for (const std::string& f : SplitList(a.feet_offsets)) offsets.push_back(std::stod(f));
    std::vector<std::vector<learn::SkillModel>> per_offset;
    for (double f : offsets) {
      std::vector<learn::SkillModel> hs;
      for (int s = 0; s < a.seeds; ++s) {
        auto db = demos(s, true);
        if (!db.ok()) return fail(db.error());
        auto sk = learn_from(*db, true, f, a.per_object);
        if (!sk.ok()) return fail(sk.error());
        hs.push_back(*sk);
      }
      per_offset.push_back(hs);
      char name[64];
      std::snprintf(name, sizeof name, "hands-only sweep %.2f m", f);
      sweep.push_back(add({name, "feet offset sweep", &*base, hs}));
    }
    EvalArgs one = a;
    one.seeds = 1;
    const auto swept = RunAll(conditions, sweep, one, a.sweep_runs, "feet-offset sweep");
    int best = 0;
    double best_rate = -1;
    for (size_t i = 0; i < sweep.size(); ++i) {
      const Json j = Summary(conditions[sweep[i]], swept, sweep[i], 0, 1);
      if (a.json) {  // one JSON object per line, like the conditions
        std::cout << Json{{"type", "sweep"}, {"condition", "hands-only"}, {"feet_offset", offsets[i]},
                          {"runs", a.sweep_runs}, {"per_object", j["per_object"]}}.dump()
                  << "\n";
      } else {
        std::printf("%-26s per object %.1f %% (%d runs of seed 1)\n", conditions[sweep[i]].name.c_str(),
                    100 * j["per_object"]["rate"].get<double>(), a.sweep_runs);
      }
      if (j["per_object"]["rate"].get<double>() > best_rate) {
        best_rate = j["per_object"]["rate"].get<double>();
        best = static_cast<int>(i);
      }
    }
    char note[96];
    std::snprintf(note, sizeof note, "free hands, feet %.2f m behind the eyes (best of the sweep)", offsets[best]);
    main_conditions.push_back(add({"hands-only", note, &*base, per_offset[best]}));
  }
  std::vector<Json> summaries;
  std::vector<Result1> all;
  for (int c : main_conditions) {
    const auto t0 = std::chrono::steady_clock::now();
    auto results = RunAll(conditions, {c}, a, a.runs, conditions[c].name);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int jobs = a.jobs > 0 ? a.jobs : std::max(1u, std::thread::hardware_concurrency());
    Json j = Summary(conditions[c], results, c, wall, jobs);
    if (a.json) {
      std::cout << j.dump() << "\n";
      for (const Result1& r : results) {
        Json t = r.error.empty() ? TrialJson(r.trial) : Json{{"type", "trial"}, {"error", r.error}};
        t["condition"] = conditions[c].name;
        std::cout << t.dump() << "\n";
      }
    } else {
      PrintSummary(j);
    }
    std::fflush(stdout);
    if (out) out->push_back(j);
    summaries.push_back(j);
    all.insert(all.end(), results.begin(), results.end());
  }
  if (!a.report.empty()) {
    Status written = WriteReport(a.report, conditions, summaries, all);
    if (!written.ok()) return fail(written.error());
    std::fprintf(stderr, "  report: %s\n", a.report.c_str());
  }
  return 0;
}

}  // namespace

// The published figures of the same idea, beside ours (docs/benchmarks.md).
int BenchAct(const BenchArgs& args, const fs::path& shared) {
  EvalArgs a;
  a.runs = args.repeat > 0 ? args.repeat : 50;
  a.seeds = 3;
  a.json = false;
  a.conditions = "embodied,hands-only,heuristic,rearranged";
  a.work = (fs::temp_directory_path() / "deimos-bench-act").string();
  std::vector<Json> s;
  if (args.json) {
    // The conditions' own lines are printed by eval with --json; here only the comparison.
  }
  const int rc = RunEval(a, &s);
  if (rc != 0) return rc;
  auto find = [&](const std::string& c) -> const Json* {
    for (const Json& j : s) {
      if (j["condition"] == c) return &j;
    }
    return nullptr;
  };
  struct Row {
    std::string figure, reference, condition, field;
    double scale = 100;
  };
  const std::vector<Row> rows = {
      {"per object, original kitchen", "89-92 % (best published, from hands-only VR demos)", "embodied", "per_object"},
      {"complete runs, original kitchen", "71-76 % (best published); 2020 reference: 1 of 23 (4 %)", "embodied", "full_runs"},
      {"per object, rearranged kitchen", "83.7 %", "rearranged", "per_object"},
      {"base candidates per object (median)", "22-57", "embodied", "base_candidates_fetch"},
      {"hands-only, per object", "89-92 %", "hands-only", "per_object"},
      {"heuristic base poses, per object", "95.8 % (hand-written heuristic, published)", "heuristic", "per_object"},
      {"heuristic base poses, complete runs", "89 %", "heuristic", "full_runs"},
  };
  std::printf("\n%-38s %-58s %s\n", "figure", "published", "Deimos");
  for (const Row& r : rows) {
    const Json* j = find(r.condition);
    if (!j) continue;
    const Json& f = (*j)[r.field];
    char ours[96];
    if (f.contains("rate")) {
      std::snprintf(ours, sizeof ours, "%.1f %% [%.1f, %.1f] of %d", 100 * f["rate"].get<double>(), 100 * f["wilson95"][0].get<double>(),
                    100 * f["wilson95"][1].get<double>(), f["trials"].get<int>());
    } else {
      std::snprintf(ours, sizeof ours, "%.0f (p90 %.0f)", f["median"].get<double>(), f["p90"].get<double>());
    }
    if (args.json) {
      std::cout << Json{{"type", "compare"}, {"figure", r.figure}, {"published", r.reference}, {"condition", r.condition},
                        {"ours", f}}.dump()
                << "\n";
    } else {
      std::printf("%-38s %-58s %s\n", r.figure.c_str(), r.reference.c_str(), ours);
    }
  }
  // Fast enough to use: the embodied condition's speed against the goals (the 2020 reference's
  // planner ran in Unreal Engine in real time).
  if (const Json* j = find("embodied")) {
    const double factor = (*j)["real_time_factor"].get<double>(), per_minute = (*j)["trials_per_minute"].get<double>();
    const double minutes_150 = per_minute > 0 ? 150 / per_minute : 0, p99 = (*j)["planning_ms"]["p99"].get<double>();
    if (args.json) {
      std::cout << Json{{"type", "speed"}, {"condition", "embodied"}, {"real_time_factor", factor}, {"goal_real_time_factor", 20},
                        {"minutes_per_150_runs", minutes_150}, {"goal_minutes_per_150_runs", 15}, {"planning_p99_ms", p99},
                        {"goal_planning_p99_ms", 100}, {"jobs", (*j)["jobs"]}}.dump()
                << "\n";
    } else {
      std::printf("%-38s %-58s %.1fx\n", "a run, simulated / wall time", "1x (real time); goal >= 20x on one core", factor);
      std::printf("%-38s %-58s %.1f min (%d jobs)\n", "150 runs of one condition", "goal <= 15 min on 2 cores", minutes_150,
                  (*j)["jobs"].get<int>());
      std::printf("%-38s %-58s %.0f ms\n", "arm planning p99", "goal <= 100 ms", p99);
    }
  }
  std::printf("policy learners on mobile kitchen pick-and-place (published): MimicGen 77 %% from 1,000 generated demos, "
              "RoboCasa 22-64 %% from 50-300\n");
  return BenchActWorlds(args, shared);
}

void AddEvalCommand(CLI::App& app) {
  auto* eval = app.add_subcommand("eval", "the robot alone: trials per condition on the same seeds, with success rates");
  auto a = std::make_shared<EvalArgs>();
  AddModelArgs(*eval, a->model);
  eval->add_option("--conditions", a->conditions,
                   "comma-separated: embodied, hands-only, heuristic, efficiency, rearranged; across worlds: embodied, transfer, "
                   "heuristic (the default there)")
      ->each([a](const std::string&) { a->conditions_given = true; });
  eval->add_option("--worlds", a->worlds, "evaluate across these worlds too, beside --world (the transfer condition's source)");
  eval->add_option("--kitchens", a->kitchens, "and across this many generated kitchens (seeds from --seed-base + 1)")
      ->check(CLI::Range(0, 1000));
  eval->add_option("--runs", a->runs, "runs per seed and condition")->check(CLI::Range(1, 100000));
  eval->add_option("--seeds", a->seeds, "seeds (each its own demonstration set and runs)")->check(CLI::Range(1, 1000));
  eval->add_option("--seed-base", a->seed_base, "shifts every seed");
  eval->add_option("--per-object", a->per_object, "embodied episodes per object (at most)");
  eval->add_option("--rearranged-world", a->rearranged, "the rearranged kitchen (default worlds/kitchen/kitchen_rearranged.json)");
  eval->add_option("--feet-offsets", a->feet_offsets, "hands-only: feet offsets to sweep (m, comma-separated)");
  eval->add_option("--sweep-runs", a->sweep_runs, "hands-only: runs per offset in the sweep");
  eval->add_option("-j,--jobs", a->jobs, "trials at once (default: one per core)");
  eval->add_option("--work", a->work, "folder for the demonstration sets (kept: a second eval reuses them)");
  eval->add_option("--report", a->report, "write an HTML report");
  eval->add_flag("--json", a->json, "one JSON object per condition and per trial");
  eval->add_flag("--no-sleep", a->no_sleep, "step the physics in every tick, also when nothing can happen in it");
  eval->callback([a] { throw ExitCode{RunEval(*a)}; });
}

}  // namespace deimos::app
