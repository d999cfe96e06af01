#pragma once
/// @file
/// A small, fast, deterministic random generator (SplitMix64) for restarts, test data and
/// scripted operators. Same seed, same sequence, on every platform.

#include <cstdint>

namespace deimos {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed = 1) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * (static_cast<double>(Next() >> 11) * 0x1.0p-53); }

 private:
  std::uint64_t state_;
};

}  // namespace deimos
