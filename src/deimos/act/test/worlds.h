#pragma once
// What the act tests share: a generated kitchen with a low source and a higher target.
#include <filesystem>

#include "deimos/common/testing.h"
#include "deimos/session/session.h"
#include "deimos/sim/kitchen_generator.h"

namespace deimos::act::testing {

// A generated kitchen whose source is a table (0.72 m) and whose target an island (0.94 m),
// 0.22 m higher: the kitchen of seed 16, written into `dir`.
inline Result<sim::WorldModel> LowTableHighIsland(const std::filesystem::path& dir) {
  sim::KitchenOptions o;
  o.seed = 16;
  auto k = sim::GenerateKitchen(o);
  if (!k.ok()) return k.error();
  if (Status s = sim::WriteKitchen(*k, dir, deimos::testing::SourceDir() / "worlds/kitchen"); !s.ok()) return s.error();
  Diagnostics d;
  return session::LoadWorld(dir / k->world_file, {}, d);
}

}  // namespace deimos::act::testing
