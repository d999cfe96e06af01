// deimos eval --worlds ... --kitchens N: the robot alone across worlds, per world and pooled.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>

#include "deimos/act/world_evaluation.h"
#include "deimos/session/session.h"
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

int RunEvalWorlds(const WorldsEvalArgs& a) {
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
  if (!a.json) {
    std::printf("%-24s %-10s %-23s  %-23s  %-11s  %s\n", "world", "condition", "per object [95 % CI]", "complete runs", "base cand.",
                "scripted person");
  }
  std::map<std::string, std::vector<const act::ConditionResult*>> kitchens, all;
  for (const act::ConditionResult& r : eval->results) {
    const Json j = ResultJson(r, "world");
    if (a.json) {
      Json line = j;
      const act::DemoResult& d = *demos[r.world];
      line["demos"] = {{"pick_and_places", d.episodes}, {"placed", d.placed}, {"learned", d.learned}, {"left_out", d.left_out}};
      std::cout << line.dump() << "\n";
    } else {
      PrintRow(j, demo_text(r.world));
    }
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
      if (a.json) {
        std::cout << j.dump() << "\n";
        continue;
      }
      PrintRow(j, worst ? "lowest " + worst->world + " " + RateText(j["lowest"]["per_object"]) : "");
      for (const auto& [why, n] : j["failures"].items()) std::printf("%37s failed %-38s %d\n", "", why.c_str(), n.get<int>());
    }
  }
  if (!a.json) std::printf("%zu worlds, %d runs x %d seeds per condition, %.1f min\n", worlds.size(), a.runs, a.seeds, minutes);
  return 0;
}

}  // namespace deimos::app
