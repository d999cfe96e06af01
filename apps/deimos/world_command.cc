// deimos world generate: kitchens for the robot alone and for people, one folder per seed.
#include <cstdio>
#include <iostream>

#include "cli_common.h"
#include "learn_common.h"
#include "deimos/session/session.h"
#include "deimos/sim/kitchen_generator.h"
#include "deimos/sim/simulation.h"

namespace deimos::app {

namespace {

struct GenerateArgs {
  sim::KitchenOptions options;
  std::filesystem::path out;
  int count = 1;
  std::vector<int> obstacles;
  std::vector<double> room;
};

}  // namespace

Result<sim::WorldModel> MakeKitchen(const sim::KitchenOptions& options, const std::filesystem::path& dir,
                                    sim::GeneratedKitchen* made) {
  auto kitchen = sim::GenerateKitchen(options);
  if (!kitchen.ok()) return kitchen.error();
  if (Status s = sim::WriteKitchen(*kitchen, dir, DataDir() / "worlds/kitchen"); !s.ok()) return s.error();
  Diagnostics diagnostics;
  auto world = session::LoadWorld(dir / kitchen->world_file, {}, diagnostics);
  if (world.ok() && made) *made = std::move(kitchen).value();
  return world;
}

namespace {

// Writes the kitchen of `seed` into `dir` and loads it back as a session would: the world file,
// its furniture, its simulation.
Result<sim::GeneratedKitchen> MakeOne(sim::KitchenOptions options, std::uint64_t seed, const std::filesystem::path& dir) {
  options.seed = seed;
  sim::GeneratedKitchen kitchen;
  auto world = MakeKitchen(options, dir, &kitchen);
  if (!world.ok()) return world.error();
  auto model = sim::SimModel::Create(*world);
  if (!model.ok()) return model.error();
  return kitchen;
}

int Run(const GenerateArgs& a) {
  sim::KitchenOptions options = a.options;
  if (a.obstacles.size() == 2) options.min_obstacles = a.obstacles[0], options.max_obstacles = a.obstacles[1];
  if (a.room.size() == 2) options.min_room = a.room[0], options.max_room = a.room[1];
  for (int k = 0; k < a.count; ++k) {
    const std::uint64_t seed = options.seed + k;
    const std::filesystem::path dir = a.count == 1 ? a.out : a.out / ("kitchen_" + std::to_string(seed));
    auto made = MakeOne(options, seed, dir);
    if (!made.ok()) {
      std::cerr << "deimos world generate: " << made.error().message << "\n";
      return 1;
    }
    std::printf("%s: %s\n", (dir / made->world_file).c_str(), made->summary.c_str());
  }
  return 0;
}

}  // namespace

void AddWorldCommand(CLI::App& app) {
  CLI::App* world = app.add_subcommand("world", "Worlds: generate kitchens (docs/worlds.md)");
  world->require_subcommand(1);
  auto a = std::make_shared<GenerateArgs>();
  CLI::App* gen = world->add_subcommand("generate", "a kitchen for a seed: furniture URDF, textures, a world file with the breakfast task");
  gen->add_option("--seed", a->options.seed, "the kitchen's seed (the same seed, the same kitchen)");
  gen->add_option("-o,--output", a->out, "folder to write (with --count: one folder kitchen_<seed> in it per seed)")->required();
  gen->add_option("--count", a->count, "kitchens of the seeds from --seed on")->check(CLI::Range(1, 10000));
  gen->add_option("--min-height", a->options.min_height, "m: the lowest working surface (default 0.70)");
  gen->add_option("--max-height", a->options.max_height, "m: the highest working surface (default 1.00)");
  gen->add_option("--max-height-difference", a->options.max_height_difference, "m between source and target (default 0.25)");
  gen->add_option("--obstacles", a->obstacles, "MIN MAX obstacles near the work areas (default 1 3)")->expected(2);
  gen->add_option("--room", a->room, "MIN MAX m: each side of the room (default 6 9)")->expected(2);
  gen->add_option("--clearance", a->options.clearance, "m: the radius of the base that must reach both work areas (default 0.40)");
  gen->callback([a] { throw ExitCode{Run(*a)}; });
}

}  // namespace deimos::app
