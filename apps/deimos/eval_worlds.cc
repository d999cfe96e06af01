// deimos eval --worlds ... --kitchens N: the robot alone across worlds, per world and pooled.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>

#include "deimos/act/world_evaluation.h"
#include "bench_common.h"
#include "deimos/session/session.h"
#include "eval_report.h"
#include "learn_common.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

// A rate (RateJson) as text: its percentage and Wilson interval.
std::string RateText(const Json& r) {
  char b[64];
  std::snprintf(b, sizeof b, "%5.1f %% [%5.1f, %5.1f]", 100 * r["rate"].get<double>(), 100 * r["wilson95"][0].get<double>(),
                100 * r["wilson95"][1].get<double>());
  return b;
}

Json ResultJson(const act::ConditionResult& r, const std::string& type) {
  Json per_object = Json::object();
  for (const auto& [o, kn] : r.per_object) per_object[o] = RateJson(kn.first, kn.second);
  Json failures = Json::object();
  for (const auto& [why, n] : r.failures) failures[why] = n;
  return Json{{"type", type},
              {"world", r.world},
              {"condition", r.condition},
              {"per_object", RateJson(r.successes, r.objects)},
              {"full_runs", RateJson(r.full, r.runs)},
              {"objects", per_object},
              {"failures", failures},
              {"errors", r.errors},
              {"fetch_candidates_median", act::Median(r.fetch_candidates)},
              {"deliver_candidates_median", act::Median(r.deliver_candidates)},
              {"real_time_factor", r.wall_seconds > 0 ? r.sim_seconds / r.wall_seconds : 0.0}};
}

// Sums results of one condition over worlds.
act::ConditionResult Pool(const std::vector<const act::ConditionResult*>& of, const std::string& name) {
  act::ConditionResult p;
  p.world = name;
  for (const act::ConditionResult* r : of) {
    p.condition = r->condition;
    p.runs += r->runs, p.full += r->full, p.objects += r->objects, p.successes += r->successes, p.errors += r->errors;
    for (const auto& [o, kn] : r->per_object) p.per_object[o].first += kn.first, p.per_object[o].second += kn.second;
    for (const auto& [why, n] : r->failures) p.failures[why] += n;
    p.fetch_candidates.insert(p.fetch_candidates.end(), r->fetch_candidates.begin(), r->fetch_candidates.end());
    p.deliver_candidates.insert(p.deliver_candidates.end(), r->deliver_candidates.begin(), r->deliver_candidates.end());
    p.sim_seconds += r->sim_seconds, p.wall_seconds += r->wall_seconds;
  }
  return p;
}

void PrintRow(const Json& j, const std::string& demos) {
  std::printf("%-24s %-10s %s  %s  %4.1f / %-4.1f  %s\n", j["world"].get<std::string>().c_str(), j["condition"].get<std::string>().c_str(),
              RateText(j["per_object"]).c_str(), RateText(j["full_runs"]).c_str(), j["fetch_candidates_median"].get<double>(),
              j["deliver_candidates_median"].get<double>(), demos.c_str());
}

}  // namespace

int RunEvalWorlds(const WorldsEvalArgs& a, std::vector<Json>* rows) {
  auto fail = [](const std::string& m) {
    std::cerr << "deimos eval: " << m << "\n";
    return 1;
  };
  auto base = LoadAll(a.model);
  if (!base.ok()) return fail(base.error().message);
  const fs::path work = a.work.empty() ? fs::temp_directory_path() / ("deimos-eval-" + std::to_string(getpid())) : fs::path(a.work);
  std::vector<act::EvalWorld> worlds{{base->world.name, base->world}};
  for (const fs::path& file : a.worlds) {
    Diagnostics d;
    auto w = session::LoadWorld(file, a.model.package_path, d);
    if (!w.ok()) return fail(w.error().message);
    worlds.push_back({w->name, *w});
  }
  const size_t first_kitchen = worlds.size();
  for (int k = 0; k < a.kitchens; ++k) {
    sim::KitchenOptions o;
    o.seed = a.seed_base + k + 1;
    auto w = MakeKitchen(o, work / "kitchens" / ("kitchen_" + std::to_string(o.seed)));
    if (!w.ok()) return fail(w.error().message);
    worlds.push_back({w->name, *w});
  }
  act::WorldEvalSpec spec;
  spec.conditions = SplitList(a.conditions);
  spec.runs = a.runs, spec.seeds = a.seeds, spec.seed_base = a.seed_base, spec.per_object = a.per_object, spec.jobs = a.jobs;
  spec.sleep = !a.no_sleep;
  spec.work = work;
  spec.progress = [](const std::string& label, int done, int total) {
    std::fprintf(stderr, "\r  %-16s %d/%d%s", label.c_str(), done, total, done == total ? "\n" : "");
  };
  const auto t0 = std::chrono::steady_clock::now();
  auto eval = act::EvaluateWorlds(base->robot, base->profile, worlds, spec);
  if (!eval.ok()) return fail(eval.error().message);
  const double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60;
  std::map<std::string, const act::DemoResult*> demos;
  for (const act::DemoResult& d : eval->demos) demos[d.world] = &d;
  auto demo_text = [&](const std::string& world) {
    const act::DemoResult& d = *demos[world];
    std::string s = std::to_string(d.placed) + "/" + std::to_string(d.episodes) + " placed";
    for (const auto& [why, n] : d.left_out) s += ", " + std::to_string(n) + " " + why;
    return s;
  };
  const bool text = !a.json && !a.quiet;
  if (text) {
    std::printf("%-24s %-10s %-23s  %-23s  %-11s  %s\n", "world", "condition", "per object [95 % CI]", "complete runs", "base cand.",
                "scripted person");
  }
  std::vector<Json> world_rows, pooled_rows;
  std::map<std::string, std::vector<const act::ConditionResult*>> kitchens, all;
  for (const act::ConditionResult& r : eval->results) {
    Json line = ResultJson(r, "world");
    const act::DemoResult& d = *demos[r.world];
    line["demos"] = {{"pick_and_places", d.episodes}, {"placed", d.placed}, {"learned", d.learned}, {"left_out", d.left_out}};
    if (a.json) std::cout << line.dump() << "\n";
    if (text) PrintRow(line, demo_text(r.world));
    world_rows.push_back(line);
    all[r.condition].push_back(&r);
    const bool generated = std::any_of(worlds.begin() + first_kitchen, worlds.end(), [&](const act::EvalWorld& w) { return w.name == r.world; });
    if (generated) kitchens[r.condition].push_back(&r);
  }
  // Pooled over the generated kitchens, with the lowest kitchen, and over every world.
  for (const std::string& c : spec.conditions) {
    for (auto* group : {&kitchens, &all}) {
      if (!group->count(c)) continue;
      const std::string name = group == &kitchens ? std::to_string((*group)[c].size()) + " generated kitchens" : "all " + std::to_string((*group)[c].size()) + " worlds";
      Json j = ResultJson(Pool((*group)[c], name), "pooled");
      const act::ConditionResult* worst = nullptr;
      for (const act::ConditionResult* r : (*group)[c]) {
        if (!worst || r->successes * worst->objects < worst->successes * r->objects) worst = r;
      }
      if (worst) j["lowest"] = {{"world", worst->world}, {"per_object", RateJson(worst->successes, worst->objects)}};
      j["generated"] = group == &kitchens;
      pooled_rows.push_back(j);
      if (a.json) std::cout << j.dump() << "\n";
      if (!text) continue;
      PrintRow(j, worst ? "lowest " + worst->world + " " + RateText(j["lowest"]["per_object"]) : "");
      for (const auto& [why, n] : j["failures"].items()) std::printf("%37s failed %-38s %d\n", "", why.c_str(), n.get<int>());
    }
  }
  if (text) std::printf("%zu worlds, %d runs x %d seeds per condition, %.1f min\n", worlds.size(), a.runs, a.seeds, minutes);
  if (!a.report.empty()) {
    Status written = WriteWorldsReport(a.report, worlds, *eval, world_rows, pooled_rows);
    if (!written.ok()) return fail(written.error().message);
    std::fprintf(stderr, "  report: %s\n", a.report.c_str());
  }
  if (rows) {
    rows->insert(rows->end(), world_rows.begin(), world_rows.end());
    rows->insert(rows->end(), pooled_rows.begin(), pooled_rows.end());
  }
  return 0;
}

// Across worlds (docs/benchmarks.md, "The robot alone in any kitchen"): the project's kitchen, the
// IAI kitchen (when the shared data is there) and generated kitchens, 10 runs of 1 seed per world
// and condition, a row per world beside the published figure of the lab's own kitchen.
int BenchActWorlds(const BenchArgs& args, const fs::path& shared) {
  const int kitchens = args.kitchens < 0 ? 20 : args.kitchens;
  if (kitchens == 0) return 0;
  WorldsEvalArgs w;
  const fs::path iai = shared / "worlds";
  if (!shared.empty() && fs::exists(iai / "iai_kitchen")) {
    w.worlds.push_back(DataDir() / "worlds/iai_kitchen/iai_kitchen.json");
    w.model.package_path.push_back(iai);
  }
  w.kitchens = kitchens;
  w.seed_base = args.seed_base;
  w.runs = 10;
  w.seeds = 1;
  w.quiet = true;
  w.work = (fs::temp_directory_path() / "deimos-bench-act-worlds").string();
  std::vector<Json> rows;
  const auto t0 = std::chrono::steady_clock::now();
  if (const int rc = RunEvalWorlds(w, &rows); rc != 0) return rc;
  const double minutes = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 60;
  const std::string published = "89-92 % (the lab's own kitchen only)";
  // world -> condition -> its row
  std::vector<std::string> order;
  std::map<std::string, std::map<std::string, const Json*>> by_world;
  for (const Json& j : rows) {
    const std::string world = j["world"].get<std::string>();
    if (!by_world.count(world)) order.push_back(world);
    by_world[world][j["condition"].get<std::string>()] = &j;
  }
  auto cell = [](const Json* j) {
    if (!j) return std::string("-");
    char b[64];
    std::snprintf(b, sizeof b, "%.1f %% [%.1f, %.1f]", 100 * (*j)["per_object"]["rate"].get<double>(),
                  100 * (*j)["per_object"]["wilson95"][0].get<double>(), 100 * (*j)["per_object"]["wilson95"][1].get<double>());
    return std::string(b);
  };
  if (!args.json) {
    std::printf("\nacross worlds: per object, 10 runs x 1 seed per world and condition (kitchens of seeds %llu-%llu), %.1f min\n",
                static_cast<unsigned long long>(w.seed_base + 1), static_cast<unsigned long long>(w.seed_base + kitchens), minutes);
    std::printf("%-26s %-24s %-24s %-24s %-12s %s\n", "world", "embodied", "transfer", "heuristic", "person", "published");
  }
  for (const std::string& world : order) {
    auto& c = by_world[world];
    const Json* any = c.begin()->second;
    std::string person = "-";
    if (any->contains("demos")) {
      person = std::to_string((*any)["demos"]["placed"].get<int>()) + "/" + std::to_string((*any)["demos"]["pick_and_places"].get<int>());
    }
    if (args.json) {
      Json line{{"type", "compare_world"}, {"world", world}, {"published", published}, {"pooled", (*any)["type"] == "pooled"}};
      for (const auto& [name, j] : c) line[name] = (*j)["per_object"];
      if (any->contains("demos")) line["demos"] = (*any)["demos"];
      std::cout << line.dump() << "\n";
      continue;
    }
    std::printf("%-26s %-24s %-24s %-24s %-12s %s\n", world.c_str(), cell(c["embodied"]).c_str(), cell(c["transfer"]).c_str(),
                cell(c["heuristic"]).c_str(), person.c_str(), published.c_str());
  }
  if (!args.json) {
    std::printf("goals: embodied >= 95 %% per object in every named world and pooled (no kitchen below 85 %%), transfer >= 90 %%; "
                "layout changes take published policies from 90 %% to near 0 (LIBERO)\n");
  }
  return 0;
}

}  // namespace deimos::app
