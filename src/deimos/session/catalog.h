#pragma once
/// @file
/// What rooms can be made of (docs/protocol.md, "Rooms"): robots (a URDF and its profile),
/// worlds, and each world's task cards (`<world's folder>/tasks/*.json`), loaded and checked
/// once; a session made from a choice of them. `deimos serve` offers it in its lobby; any
/// thread may call Create() at any time.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/session/session.h"
#include "deimos/session/task_card.h"

namespace deimos::session {

struct CatalogRobot {
  std::filesystem::path urdf, profile;
};

class Catalog {
 public:
  /// Loads every robot and world and reads the task cards beside each world. Errors name the
  /// file that failed (a card that does not fit its world included); warnings go to `diagnostics`.
  static Result<std::shared_ptr<const Catalog>> Load(const std::vector<CatalogRobot>& robots,
                                                     const std::vector<std::filesystem::path>& worlds,
                                                     const std::vector<std::filesystem::path>& package_path,
                                                     Diagnostics& diagnostics, SessionOptions options = {});

  struct Robot {
    std::string name;
    std::shared_ptr<const model::RobotModel> model;
    embody::RobotProfile profile;
  };
  struct World {
    std::string name;  ///< its file's stem, e.g. "kitchen_rearranged"
    std::shared_ptr<const sim::WorldModel> model;
    std::vector<TaskCard> tasks;  ///< the world's whole task first, then its cards by file name
  };
  const std::vector<Robot>& robots() const { return robots_; }
  const std::vector<World>& worlds() const { return worlds_; }

  struct Made {
    std::unique_ptr<Session> session;
    TaskCard task;
    std::string robot, world;  ///< the names chosen
  };
  /// A session of robot `robot` in world `world` asked to do task `task` (names; empty: the
  /// first of each). Errors name what is not in the catalog and list what is.
  Result<Made> Create(const std::string& robot, const std::string& world, const std::string& task) const;

  /// {"robots":[{"name","dofs"}], "worlds":[{"name","tasks":[{"name","title","text","objects"}]}]}.
  std::string Json() const;

 private:
  Catalog() = default;
  std::vector<Robot> robots_;
  std::vector<World> worlds_;
  SessionOptions options_;
};

}  // namespace deimos::session
