// deimos bench sim: the time of one 90 Hz tick of the physics kitchen (MuJoCo's 8 physics steps,
// the kinematic robot, grasp logic, contact, support and collision events) while a scripted
// person inside the PR2 does the kitchen episodes, and of the whole tick with the body mapping.
#include <iomanip>
#include <iostream>

#include "bench_common.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/script.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/session/session.h"
#include "deimos/session/tick.h"

namespace deimos::app {

namespace fs = std::filesystem;

int BenchSim(const BenchArgs& args, const fs::path& shared) {
  const fs::path data = DataDir();
  const int repeat = args.repeat > 0 ? args.repeat : 3;
  constexpr double kGoalP99Us = 1000;
  struct Scenario {
    const char* name;
    fs::path world;  // empty: the project's kitchen
    const char* script;
  };
  const Scenario scenarios[] = {
      {"cup_to_island", {}, "cup_to_island.json"},
      {"bowl_to_island", {}, "bowl_to_island.json"},
      {"spoon_to_island", {}, "spoon_to_island.json"},
      {"open_drawer", {}, "open_drawer.json"},
      {"cup_in_drawer", {}, "cup_in_drawer.json"},
      {"base_into_island", {}, "base_into_island.json"},
      {"iai_kitchen_walk", shared / "worlds/iai_kitchen/urdf/IAI_kitchen.urdf", "base_into_island.json"},
  };
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto robot = model::LoadUrdfFile(data / "robots/pr2/pr2.urdf", options, d);
  if (!robot.ok()) {
    std::cerr << "deimos bench sim: " << robot.error().message << "\n";
    return 1;
  }
  auto profile = embody::LoadProfile(data / "profiles/pr2.json", **robot);
  if (!profile.ok()) {
    std::cerr << "deimos bench sim: " << profile.error().message << "\n";
    return 1;
  }
  if (!args.json) {
    std::cout << "deimos bench sim: one 90 Hz tick of the world (8 MuJoCo steps of 1/720 s, kinematic PR2, grasps, "
                 "events) during the scripted kitchen episodes, " << repeat << " runs each\n"
                 "goal: world tick p99 <= 1 ms. The 2020 reference (Unreal/PhysX, grasp by ray and attach) published no "
                 "tick times; its grasp closed the fingers through the objects and its collisions were only drawn.\n\n"
              << std::left << std::setw(18) << "scenario" << std::right << std::setw(7) << "ticks" << std::setw(9) << "geoms"
              << std::setw(11) << "world p50" << std::setw(11) << "world p99" << std::setw(11) << "world max"
              << std::setw(14) << "+mapping p99" << std::setw(8) << "goal" << "   (us)\n";
  }
  int failures = 0;
  for (const Scenario& sc : scenarios) {
    Diagnostics wd;
    auto world = session::LoadWorld(sc.world.empty() ? data / "worlds/kitchen/kitchen.json" : sc.world,
                                   {shared / "worlds"}, wd);
    if (!world.ok()) {
      std::cerr << "deimos bench sim: " << world.error().message << "\n";
      ++failures;
      continue;
    }
    auto session = session::Session::Create(*robot, *profile, *world);
    if (!session.ok()) {
      std::cerr << "deimos bench sim: " << session.error().message << "\n";
      ++failures;
      continue;
    }
    std::vector<double> world_us, total_us;
    int events = 0;
    for (int r = 0; r < repeat; ++r) {
      (*session)->Reset();
      auto script = embody::LoadScript(data / "worlds/kitchen/scripts" / sc.script, world->X_WB_start);
      if (!script.ok()) {
        std::cerr << "deimos bench sim: " << script.error().message << "\n";
        return 1;
      }
      session::ScriptCommander commander(*script->op);
      session::Run(**session, commander, nullptr, [&](const session::Session& s, const session::Command&) {
        world_us.push_back(s.last_world_seconds() * 1e6);
        total_us.push_back((s.last_world_seconds() + s.last_mapping_seconds()) * 1e6);
        events += static_cast<int>(s.world().events().size());
      });
    }
    int geoms = 0;
    for (const auto& l : world->furniture->links()) geoms += static_cast<int>(l.collisions.size());
    for (const auto& l : (*robot)->links()) geoms += static_cast<int>(l.collisions.size());
    for (const auto& o : world->objects) geoms += static_cast<int>(o.model->link(0).collisions.size());
    const double p50 = Quantile(world_us, 0.5), p99 = Quantile(world_us, 0.99), max = Quantile(world_us, 1.0);
    const double total_p99 = Quantile(total_us, 0.99);
    const bool met = p99 <= kGoalP99Us;
    if (args.json) {
      Json j = {{"area", "sim"},          {"scenario", sc.name},   {"world", world->name},
                {"ticks", world_us.size()}, {"geoms", geoms},        {"events", events / repeat},
                {"world_p50_us", p50},    {"world_p99_us", p99},   {"world_max_us", max},
                {"session_p50_us", Quantile(total_us, 0.5)},       {"session_p99_us", total_p99},
                {"goal_p99_us", kGoalP99Us}, {"goal_met", met}};
      std::cout << j.dump() << "\n";
    } else {
      std::cout << std::left << std::setw(18) << sc.name << std::right << std::fixed << std::setprecision(0) << std::setw(7)
                << world_us.size() << std::setw(9) << geoms << std::setw(11) << p50 << std::setw(11) << p99 << std::setw(11)
                << max << std::setw(14) << total_p99 << std::setw(8) << (met ? "met" : "MISSED") << "\n";
    }
  }
  return failures ? 1 : 0;
}

}  // namespace deimos::app
