#pragma once
/// @file
/// The layout a generated kitchen is made from (kitchen_generator.cc chooses it,
/// kitchen_writer.cc writes it): internal to the generator, in the world frame (m, rad).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "deimos/sim/kitchen_generator.h"

namespace deimos::sim::internal {

/// splitmix64 random numbers: the same for a seed on every platform.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed * 0x2545F4914F6CDD1Dull + 1) {}
  double Uniform(double lo, double hi);
  int Int(int lo, int hi);  ///< lo..hi, both included

 private:
  std::uint64_t state_;
};

/// A rectangle on the floor (centre, yaw, half sizes along its own x and y), or a disc of
/// radius half.x() when `round`.
struct Footprint {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double yaw = 0;
  Eigen::Vector2d half = Eigen::Vector2d::Zero();
  bool round = false;
  Eigen::Vector2d ToLocal(const Eigen::Vector2d& p_W) const;
  Eigen::Vector2d ToWorld(const Eigen::Vector2d& p_L) const;
  double Distance(const Eigen::Vector2d& p_W) const;  ///< 0 inside
  bool Overlaps(const Footprint& other, double margin) const;
};

enum class PieceKind { kCounter, kIsland, kTable, kShelf };

/// A piece of furniture with a working surface on top. Its frame: at the centre of its
/// footprint on the floor, x from the working edge (at x = -depth/2, facing -x) into it.
struct Piece {
  PieceKind kind = PieceKind::kCounter;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double yaw = 0, depth = 0, width = 0, height = 0;
  std::optional<std::pair<double, double>> sink;  ///< y range of the basin (counters)
  std::vector<double> drawers, doors;             ///< y centres of their fronts (0.46 m wide)
  Footprint Outline() const;
  /// The floor in front of the working edge that is kept free, `zone` deep.
  Footprint FrontZone(double zone) const;
  Eigen::Vector2d ToWorld(const Eigen::Vector2d& p_L) const;
  /// The y range of the top that objects may stand on (not over the sink, 5 cm from the ends).
  std::pair<double, double> FreeSpan() const {
    const double a = -width / 2 + 0.05, b = width / 2 - 0.05;
    if (!sink) return {a, b};
    const double left = sink->first - 0.05 - a, right = b - sink->second - 0.05;
    return left >= right ? std::pair{a, sink->first - 0.05} : std::pair{sink->second + 0.05, b};
  }
};

enum class ObstacleKind { kChair = 0, kBin = 1, kStool = 2 };

struct Obstacle {
  ObstacleKind kind = ObstacleKind::kChair;
  double yaw = 0, size = 0, height = 0;  ///< size: the radius (a chair's half width)
  Footprint outline;
};

/// Everything a kitchen is: pieces[0] is the source, pieces[1] the target, then other furniture.
struct Layout {
  Eigen::Vector2d room = Eigen::Vector2d::Zero();  ///< side lengths, centred on the origin
  std::vector<Piece> pieces;
  std::vector<Obstacle> obstacles;
  /// Bowl, cup, spoon: where they start (x in from the source's edge, y in its frame, yaw) and
  /// where they go (the same on the target).
  std::array<Eigen::Vector3d, 3> spawns, places;
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  double start_yaw = 0;
};

/// The URDF, the world file and the task card of `layout`.
GeneratedKitchen WriteLayout(const Layout& layout, const KitchenOptions& options);

}  // namespace deimos::sim::internal
