#pragma once
/// @file
/// A task card (docs/worlds.md, "Task cards"): what a person is asked to do in a world, a
/// subset of the places of the world's task, e.g. `worlds/kitchen/tasks/breakfast.json`. The
/// simulation judges it (TaskProgress over the card's objects); its name labels the episodes.

#include <filesystem>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/sim/world.h"

namespace deimos::session {

/// A goal on a furniture joint (a drawer pulled open, a door shut): its position within
/// [at_least, at_most] (m or rad), held still, no gripper on the part.
struct JointGoal {
  std::string joint;  ///< a furniture DOF, e.g. "drawer_joint"
  double at_least = -1e300, at_most = 1e300;
};

/// A place of the card's own on a furniture link, in that link's frame: it moves with the link
/// (the cup's place on the drawer's bottom slides out with the drawer) and is judged where the
/// link is now. World-task places (`objects`) are on a fixed surface; these need not be.
struct LinkPlace {
  std::string object;  ///< an object of the world
  std::string link;    ///< the furniture link it is to rest on, e.g. "drawer"
  int link_index = -1;  ///< that link in the furniture model
  RigidTransform X_LO = RigidTransform::Identity();  ///< the object's place in the link's frame
  bool upright = true;  ///< false for an object that lies (no tilt check)
  double within = 0.05;  ///< m, how far from its place (horizontally) it may rest
};

struct TaskCard {
  std::string name;   ///< the episodes' task label, e.g. "breakfast"
  std::string title;  ///< what the person reads, e.g. "Set the breakfast table"
  std::string text;   ///< a sentence more (may be empty)
  std::vector<std::string> objects;  ///< the places of the world's task that count, in its order
  std::vector<LinkPlace> places;     ///< then the card's own places on furniture links
  std::vector<JointGoal> joints;     ///< and the furniture joints' goals (after the places)
};

/// The card every world with a task has: all its places, named after the task.
TaskCard WholeTask(const sim::WorldModel& world);

/// Reads and checks a card against `world`. Errors name the file and the field: not JSON, a
/// missing or empty `name`, an `objects` that is not a list of the world's task places (naming
/// the ones there are), a world without a task, a `places` entry on an object or a link the
/// world does not have (naming the ones it has) or twice, a `joints` goal on a joint the furniture does
/// not have (naming the ones it has) or without a bound, a card with neither.
Result<TaskCard> LoadTaskCard(const std::filesystem::path& path, const sim::WorldModel& world);
Result<TaskCard> ParseTaskCard(const std::string& text, const std::filesystem::path& path, const sim::WorldModel& world);

}  // namespace deimos::session
