// deimos bench AREA: figures side by side with the reference implementation.
#include <functional>
#include <iostream>
#include <map>

#include "bench_common.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

const std::map<std::string, std::function<int(const BenchArgs&, const fs::path&)>>& Areas() {
  static const std::map<std::string, std::function<int(const BenchArgs&, const fs::path&)>> areas{
      {"model", BenchModel},
      {"ik", BenchIk},
      {"export", BenchExport},
      {"embody", BenchEmbody},
      {"sim", BenchSim},
      {"serve", BenchServe},
      {"rooms", BenchRooms},
      {"record", BenchRecord},
      {"act", BenchAct},
  };
  return areas;
}

int Run(const BenchArgs& args) {
  auto area = Areas().find(args.area);
  if (area == Areas().end()) {
    std::cerr << "deimos bench: unknown area '" << args.area << "'; areas:";
    for (const auto& [name, fn] : Areas()) std::cerr << " " << name;
    std::cerr << "\n";
    return 2;
  }
  const fs::path shared = FindSharedDir(args.shared);
  if (shared.empty()) {
    std::cerr << "deimos bench: cannot find the shared robots (../shared beside the repository); use --shared DIR\n";
    return 1;
  }
  return area->second(args, shared);
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Measure an area against the reference (see docs/benchmarks.md)");
  cmd->add_option("area", args->area, "what to measure: model, ik, export, embody, sim, serve, rooms, record, act")->required();
  cmd->add_flag("--json", args->json, "one JSON object per line (fields in docs/benchmarks.md)");
  cmd->add_option("--shared", args->shared, "the shared data folder (default: ../shared beside the repository)");
  cmd->add_option("--repeat", args->repeat, "repetitions where the area repeats a measurement (sim: runs of each episode, default 3)");
  cmd->add_option("--targets", args->targets, "ik: random targets per chain (default 10000)");
  cmd->add_option("--seconds", args->seconds, "ik: length of the 90 Hz stream test, s (default 60); serve: length of the run (default 20); rooms: of each step (default 10); record: (default 5)");
  cmd->add_option("--rooms", args->rooms, "rooms: the most rooms to try (default 10)")->check(CLI::Range(1, 64));
  cmd->add_option("--kitchens", args->kitchens, "act: generated kitchens in the table across worlds (default 20; 0: no such table)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--seed-base", args->seed_base, "act: the generated kitchens' seeds start after this (default 9000)");
  cmd->add_option("--db", args->db, "record: the PostgreSQL database to measure (default: a cluster started by scripts/postgres)");
  cmd->add_option("--chain", args->only, "ik: only these chains (repeatable)");
  cmd->add_option("--trace", args->trace, "ik: write every stream frame to this CSV file (chain, solver, frame, "
                                           "converged, jump, then q and the true q); embody: every arm of every frame (attached, "
                                           "near an object, residuals, detach reason, target)");
  cmd->add_option("--solver", args->solvers, "ik: only these solvers (repeatable: deimos, kdl, kdl-restarts)");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
