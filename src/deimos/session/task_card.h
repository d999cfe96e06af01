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

struct TaskCard {
  std::string name;   ///< the episodes' task label, e.g. "breakfast"
  std::string title;  ///< what the person reads, e.g. "Set the breakfast table"
  std::string text;   ///< a sentence more (may be empty)
  std::vector<std::string> objects;  ///< the places of the world's task that count, in its order
  std::vector<JointGoal> joints;     ///< and the furniture joints' goals (after the places)
};

/// The card every world with a task has: all its places, named after the task.
TaskCard WholeTask(const sim::WorldModel& world);

/// Reads and checks a card against `world`. Errors name the file and the field: not JSON, a
/// missing or empty `name`, an `objects` that is not a list of the world's task places (naming
/// the ones there are), a world without a task, a `joints` goal on a joint the furniture does
/// not have (naming the ones it has) or without a bound, a card with neither.
Result<TaskCard> LoadTaskCard(const std::filesystem::path& path, const sim::WorldModel& world);
Result<TaskCard> ParseTaskCard(const std::string& text, const std::filesystem::path& path, const sim::WorldModel& world);

}  // namespace deimos::session
