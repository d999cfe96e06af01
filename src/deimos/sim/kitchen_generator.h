#pragma once
/// @file
/// A generator of kitchens (`deimos world generate`): for a seed, a furniture URDF built from
/// primitives, a world file with the breakfast task (bowl, cup, spoon from one surface to
/// another) and a task card, valid by construction: every piece of furniture and obstacle stands
/// on the floor inside the room without touching another, the robot's start is free, the free
/// floor in front of both working surfaces is reachable from it for a base of `clearance`, and
/// the objects start and go on free parts of their surfaces (not over a sink). Across seeds it
/// varies the room, the kinds of furniture (counters along the walls, islands, tables with legs,
/// shelves), their working heights, placement and orientation, sinks, drawers and doors, one to
/// three obstacles near the work areas (chairs, bins, stools), which surface is the source and
/// which the target, and where on them the objects start and go. Deterministic for a seed on
/// every platform (its own random numbers, no std distributions).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "deimos/common/result.h"

namespace deimos::sim {

struct KitchenOptions {
  std::uint64_t seed = 1;
  double min_height = 0.70, max_height = 1.00;  ///< m: the working surfaces' heights
  double max_height_difference = 0.25;          ///< m between the source and the target
  int min_obstacles = 1, max_obstacles = 3;     ///< chairs, bins, stools near the work areas
  double min_room = 6.0, max_room = 9.0;        ///< m: each side of the room
  /// m: the radius of the round base that must get from the start to both work areas (a PR2's
  /// base is 0.67 m square: 0.47 m to its corners, but it never needs to turn at the surface).
  double clearance = 0.40;
  /// m of free floor in front of a working edge, across its whole width.
  double front_zone = 1.10;
};

/// What a generated kitchen is, for reports and tests (world frame, m, rad).
struct GeneratedKitchen {
  std::string name;        ///< "kitchen_<seed>"
  /// The world file's name, `<name>.json` (its stem names the world in the lobby: not the
  /// project's `kitchen`), and its furniture's, `<name>.urdf`.
  std::string world_file, furniture_file;
  std::string urdf;        ///< the furniture URDF's text
  std::string world_json;  ///< the world file's (furniture `furniture_file`, objects objects/*.urdf)
  std::string task_card;   ///< tasks/breakfast.json
  std::string summary;     ///< one line: the room, the source and target (kind, height), obstacles
  std::string source_kind, target_kind;  ///< counter, island, table, shelf
  double source_height = 0, target_height = 0;
  int obstacles = 0, drawers = 0, doors = 0, sinks = 0;
};

/// Generates the kitchen of `options.seed`. Errors: options out of their ranges (each names
/// the option and its range); no valid layout in 500 attempts (not seen for heights 0.70-1.00).
Result<GeneratedKitchen> GenerateKitchen(const KitchenOptions& options);

/// Writes `kitchen` into `dir` (made if missing): its world file, its URDF, tasks/breakfast.json,
/// and copies textures/*.png and objects/{bowl,cup,spoon}.urdf from `assets` (the project's
/// worlds/kitchen), so the folder stands alone. Errors name the file that could not be written.
Status WriteKitchen(const GeneratedKitchen& kitchen, const std::filesystem::path& dir, const std::filesystem::path& assets);

}  // namespace deimos::sim
