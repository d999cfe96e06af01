#pragma once
/// @file
/// WorldModel: a world described like a robot — its furniture is a URDF loaded through the model
/// module (so `deimos export` and the client render it the same way) — plus the task's objects,
/// each a one-link URDF that becomes a free body at its spawn pose. Immutable once loaded.

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/model/robot_model.h"

namespace deimos::sim {

struct WorldObject {
  std::string name;
  std::shared_ptr<const model::RobotModel> model;  ///< one link: geometry and inertia
  RigidTransform X_WO_spawn = RigidTransform::Identity();
};

/// A working surface of the furniture, as a task names it. Its frame F sits on the surface's
/// top at the middle of the edge a person works from: x into the surface, y along the edge,
/// z up. Learning and acting see surfaces only through these frames, never by name.
struct Surface {
  std::string link;                                 ///< the furniture link it belongs to
  RigidTransform X_WF = RigidTransform::Identity();
  double depth = 0;  ///< m along x from the edge
  double width = 0;  ///< m along y, centred on the frame
};

/// Where a task wants an object put: its pose in the target surface's frame.
struct Placement {
  std::string object;
  RigidTransform X_FO = RigidTransform::Identity();  ///< z = 0: on the surface
  bool upright = true;  ///< false for an object that lies (a spoon): no tilt check
};

/// A pick-and-place task: every object of `places` from the `from` surface to its place on
/// the `to` surface (the breakfast task: bowl, cup, spoon from the sink counter to the island).
struct Task {
  std::string name;
  Surface from, to;
  std::vector<Placement> places;
  /// The placement of `object`, or null.
  const Placement* PlaceOf(const std::string& object) const;
  /// Where `place` puts its object, in the world (on the `to` surface).
  RigidTransform X_WO(const Placement& place) const { return to.X_WF * place.X_FO; }
};

struct WorldModel {
  std::string name;
  std::filesystem::path source;
  std::shared_ptr<const model::RobotModel> furniture;  ///< fixed to the floor; its joints move
  std::vector<WorldObject> objects;
  RigidTransform X_WB_start = RigidTransform::Identity();  ///< where a robot starts (planar)
  bool floor = false;  ///< add a ground plane at z = 0 (for furniture that has no floor of its own)
  std::optional<Task> task;  ///< the world's task, if its file has one
  /// What the world is made of, as 16 hex digits: a 64-bit FNV-1a hash of the world file's
  /// bytes, its furniture URDF's and its objects' URDFs' (meshes and textures are not in it).
  /// An episode records it with the world's name and file (record::EpisodeInfo), so that what
  /// it is judged against later is the world it was recorded in.
  std::string content_hash;
  /// The index of the object called `name`, or -1.
  int FindObject(const std::string& name) const;
};

/// Turns the loaded furniture into what the simulation needs; the app passes the `rig` module's
/// DeriveCollisions here (sim does not read meshes itself). Errors abort the load.
using FurniturePreparer = std::function<Result<std::shared_ptr<const model::RobotModel>>(
    std::shared_ptr<const model::RobotModel>, Diagnostics&)>;

/// Reads a world file (JSON: name, furniture, robot_start, floor, objects[] {name, urdf, spawn},
/// task {name, from, to, places}; docs/worlds.md);
/// paths are relative to the file, or `package://NAME/...` URIs found on `package_path` (a world
/// file of the project's may name furniture that ships elsewhere, as the IAI kitchen's). A `.urdf` instead is a world of that furniture alone, on a
/// floor, the robot starting at the origin. Errors name the file and the field or the URDF that
/// failed. `prepare`, if set, is applied to the furniture.
Result<WorldModel> LoadWorld(const std::filesystem::path& path, const std::vector<std::filesystem::path>& package_path,
                             Diagnostics& diagnostics, const FurniturePreparer& prepare = nullptr);

/// The same for the text of a JSON world file; `path` names it in errors and anchors its
/// relative paths (the file itself is not read).
Result<WorldModel> ParseWorld(const std::string& text, const std::filesystem::path& path,
                              const std::vector<std::filesystem::path>& package_path, Diagnostics& diagnostics,
                              const FurniturePreparer& prepare = {});

}  // namespace deimos::sim
