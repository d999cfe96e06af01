// deimos eval: the robot alone, many trials per condition on the same seeds, success rates with
// 95 % Wilson intervals, failures by stage and reason, base candidates, planning time.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "deimos/act/condition_evaluation.h"
#include "deimos/act/world_evaluation.h"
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

}  // namespace

Json RateJson(int success, int trials) {
  const auto [lo, hi] = act::Wilson(success, trials);
  return {{"success", success}, {"trials", trials}, {"rate", trials ? double(success) / trials : 0.0}, {"wilson95", {lo, hi}}};
}

namespace {

// A condition's summary as --json prints it (docs/benchmarks.md).
Json SummaryJson(const act::ConditionSummary& c, int jobs) {
  Json objects = Json::object();
  for (const auto& [name, po] : c.per_object) objects[name] = RateJson(po.first, po.second);
  Json fail = Json::object();
  for (const auto& [k, v] : c.failures) fail[k] = v;
  return {{"type", "condition"},
          {"condition", c.condition},
          {"note", c.note},
          {"trials", c.trials},
          {"errors", c.errors},
          {"per_object", RateJson(c.successes, c.objects)},
          {"full_runs", RateJson(c.full, c.trials)},
          {"objects", objects},
          {"failures", fail},
          {"base_candidates_fetch", {{"median", c.fetch_median}, {"p90", c.fetch_p90}}},
          {"base_candidates_deliver", {{"median", c.deliver_median}, {"p90", c.deliver_p90}}},
          {"ik_calls_per_object", {{"median", c.ik_median}, {"p90", c.ik_p90}}},
          {"planning_ms", {{"p50", 1000 * c.plan_p50}, {"p99", 1000 * c.plan_p99}, {"queries", c.plan_queries}}},
          {"sim_seconds_per_object", c.sim_per_object},
          {"wall_seconds_per_object", c.wall_per_object},
          {"real_time_factor", c.real_time_factor},
          {"trials_per_minute", c.wall > 0 ? 60.0 * c.trials / c.wall : 0},
          {"jobs", jobs},
          {"collisions", c.collisions}};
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
Status WriteReport(const std::string& path, const std::vector<act::TrialCondition>& conditions, const std::vector<Json>& summaries,
                   const std::vector<act::ConditionTrial>& results) {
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
  std::vector<const sim::WorldModel*> worlds;
  for (const act::TrialCondition& c : conditions) {
    if (std::find(worlds.begin(), worlds.end(), c.world) == worlds.end()) worlds.push_back(c.world);
  }
  for (const sim::WorldModel* w : worlds) {
    TopView v;
    v.world = w;
    const sim::Task& task = *w->task;
    for (size_t ci = 0; ci < conditions.size(); ++ci) {
      if (conditions[ci].world != w || conditions[ci].skills.empty()) continue;
      for (const learn::ObjectSkill& s : conditions[ci].skills.front().objects) {
        const int i = w->FindObject(s.object);
        if (i < 0) continue;
        const RigidTransform E = learn::EdgeFrame(task.from, w->objects[i].X_WO_spawn.translation());
        for (const learn::GraspCandidate& g : s.grasps) v.people.push_back((E * Eigen::Vector3d(g.base[0], g.base[1], 0)).head<2>());
      }
      break;
    }
    for (const act::ConditionTrial& r : results) {
      if (conditions[r.condition].world != w || v.tried.size() > act::ConditionResult::kMaxTried) continue;
      v.tried.insert(v.tried.end(), r.trial.tried.begin(), r.trial.tried.end());
      for (const ObjectOutcome& o : r.trial.objects) v.ends.push_back(o.end);
    }
    out << "<h2>" << w->name << "</h2><p><small>grey: furniture; blue: where the people stood; green/red: where the "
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
  auto fail = [](const std::string& m) {
    std::cerr << "deimos eval: " << m << "\n";
    return 1;
  };
  auto base = LoadAll(a.model);
  if (!base.ok()) return fail(base.error().message);
  act::WorldConditionsSpec spec;
  spec.conditions = SplitList(a.conditions);
  for (const std::string& c : spec.conditions) {
    if (c != "embodied" && c != "hands-only" && c != "heuristic" && c != "efficiency" && c != "rearranged") {
      std::cerr << "deimos eval: --conditions: unknown condition '" << c
                << "' (embodied, hands-only, heuristic, efficiency, rearranged)\n";
      return 2;
    }
  }
  std::optional<Loaded> rearranged;
  if (std::find(spec.conditions.begin(), spec.conditions.end(), "rearranged") != spec.conditions.end()) {
    ModelArgs m = a.model;
    m.world = a.rearranged.empty() ? DataDir() / "worlds/kitchen/kitchen_rearranged.json" : a.rearranged;
    auto r = LoadAll(m);
    if (!r.ok()) return fail(r.error().message);
    rearranged = std::move(r).value();
    spec.rearranged = &rearranged->world;
  }
  spec.work = a.work.empty() ? fs::temp_directory_path() / ("deimos-eval-" + std::to_string(getpid())) : fs::path(a.work);
  spec.per_object = a.per_object;
  spec.sweep_runs = a.sweep_runs;
  spec.feet_offsets.clear();
  for (const std::string& f : SplitList(a.feet_offsets)) spec.feet_offsets.push_back(std::stod(f));
  spec.trials.runs = a.runs, spec.trials.seeds = a.seeds, spec.trials.seed_base = a.seed_base, spec.trials.jobs = a.jobs;
  spec.trials.sleep = !a.no_sleep;
  spec.trials.progress = [](const std::string& label, int n, int total) {
    const int width = 40, filled = static_cast<int>(width * static_cast<long>(n) / total);
    std::fprintf(stderr, "\r  %-22s [%s%s] %d/%d%s", label.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), n, total, n == total ? "\n" : "");
  };
  const int jobs = a.jobs > 0 ? a.jobs : std::max(1u, std::thread::hardware_concurrency());
  std::vector<Json> summaries;
  spec.done = [&](const act::ConditionSummary& c, const std::vector<act::ConditionTrial>& trials) {
    Json j = SummaryJson(c, jobs);
    if (a.json) {
      std::cout << j.dump() << "\n";
      for (const act::ConditionTrial& r : trials) {
        Json t = r.error.empty() ? TrialJson(r.trial) : Json{{"type", "trial"}, {"error", r.error}};
        t["condition"] = c.condition;
        std::cout << t.dump() << "\n";
      }
    } else {
      PrintSummary(j);
    }
    std::fflush(stdout);
    if (out) out->push_back(j);
    summaries.push_back(j);
  };
  spec.swept = [&](const std::vector<act::SweepPoint>& sweep) {
    for (const act::SweepPoint& p : sweep) {
      const Json j = SummaryJson(p.summary, jobs);
      if (a.json) {  // one JSON object per line, like the conditions
        std::cout << Json{{"type", "sweep"}, {"condition", "hands-only"}, {"feet_offset", p.feet_offset},
                          {"runs", a.sweep_runs}, {"per_object", j["per_object"]}}.dump()
                  << "\n";
      } else {
        std::printf("%-26s per object %.1f %% (%d runs of seed 1)\n", p.summary.condition.c_str(),
                    100 * j["per_object"]["rate"].get<double>(), a.sweep_runs);
      }
    }
  };
  auto eval = act::EvaluateConditions(base->robot, base->profile, base->world, spec);
  if (!eval.ok()) return fail(eval.error().message);
  if (!a.report.empty()) {
    Status written = WriteReport(a.report, eval->conditions, summaries, eval->trials);
    if (!written.ok()) return fail(written.error().message);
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
