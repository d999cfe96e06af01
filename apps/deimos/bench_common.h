#pragma once
/// @file
/// What the `deimos bench` areas share.

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_common.h"

namespace deimos::app {

struct BenchArgs {
  std::string area;
  bool json = false;
  std::filesystem::path shared;
  int repeat = 0;      ///< 0: the area's default
  int targets = 0;     ///< ik: random targets per chain (0: 10,000)
  double seconds = 0;  ///< ik: length of the stream test (0: 60 s)
  std::vector<std::string> only;     ///< ik: restrict to these chains
  std::vector<std::string> solvers;  ///< ik: restrict to these solvers
  std::filesystem::path trace;       ///< ik: write every stream frame here (CSV)
  std::string db;                    ///< record: a PostgreSQL URL (default: scripts/postgres's "bench" cluster)
  int rooms = 0;                     ///< rooms: the most rooms to try (0: 10)
  int kitchens = -1;                 ///< act: generated kitchens of the table across worlds (-1: 20; 0: none)
  std::uint64_t seed_base = 9000;    ///< act: the generated kitchens' seeds are seed_base + 1 ...
};

using BenchClock = std::chrono::steady_clock;

inline double Seconds(BenchClock::duration d) { return std::chrono::duration<double>(d).count(); }

/// The p-quantile (0..1) of `v` (sorted copy, nearest rank).
inline double Quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return v[i];
}

inline double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

int BenchModel(const BenchArgs& args, const std::filesystem::path& shared);
int BenchIk(const BenchArgs& args, const std::filesystem::path& shared);
int BenchExport(const BenchArgs& args, const std::filesystem::path& shared);
int BenchEmbody(const BenchArgs& args, const std::filesystem::path& shared);
int BenchSim(const BenchArgs& args, const std::filesystem::path& shared);
int BenchServe(const BenchArgs& args, const std::filesystem::path& shared);
int BenchRecord(const BenchArgs& args, const std::filesystem::path& shared);
int BenchRooms(const BenchArgs& args, const std::filesystem::path& shared);
int BenchAct(const BenchArgs& args, const std::filesystem::path& shared);

}  // namespace deimos::app
