#pragma once
// What the act tests share: a generated kitchen with a low source and a higher target.
#include <filesystem>

#include "deimos/session/test/kitchen.h"

namespace deimos::act::testing {

using session::testing::GeneratedKitchen;

// A generated kitchen whose source is a table (0.72 m) and whose target an island (0.94 m),
// 0.22 m higher: the kitchen of seed 16, written into `dir`.
inline Result<sim::WorldModel> LowTableHighIsland(const std::filesystem::path& dir) { return GeneratedKitchen(16, dir); }

// A generated kitchen whose source is a shelf at 0.75 m (its board above the cup) and whose
// target a counter at 0.97 m: the kitchen of seed 15003, written into `dir`.
inline Result<sim::WorldModel> LowShelfHighCounter(const std::filesystem::path& dir) { return GeneratedKitchen(15003, dir); }

// A generated kitchen whose source is a shelf at 0.99 m and whose target a table at 0.76 m:
// the kitchen of seed 12019, written into `dir`, its spoon replaced by a second cup ("cup2",
// upright at the spoon's place) for skills that know only the cup.
inline Result<sim::WorldModel> HighShelfLowTableTwoCups(const std::filesystem::path& dir) {
  auto w = GeneratedKitchen(12019, dir);
  if (!w.ok()) return w.error();
  const int cup = w->FindObject("cup"), spoon = w->FindObject("spoon");
  if (cup < 0 || spoon < 0 || !w->task) return InvalidInput("kitchen 12019 has no cup, spoon or task");
  RigidTransform X_WO = w->objects[cup].X_WO_spawn;
  X_WO.translation() = w->objects[spoon].X_WO_spawn.translation();
  w->objects[spoon] = w->objects[cup];
  w->objects[spoon].name = "cup2";
  w->objects[spoon].X_WO_spawn = X_WO;
  for (sim::Placement& p : w->task->places) {
    if (p.object != "spoon") continue;
    p.object = "cup2";
    p.upright = true;
    p.X_FO.linear().setIdentity();
  }
  return w;
}

}  // namespace deimos::act::testing
