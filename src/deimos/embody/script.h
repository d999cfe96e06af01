#pragma once
/// @file
/// Operator scripts: a scripted operator's activities as a JSON file (docs/scripts.md), so an
/// episode can be written down, run headless (`deimos sim --script`) and replayed identically.
/// Positions are in the world frame; the parser turns them into the person's stage frame.

#include <filesystem>
#include <string>

#include "deimos/common/result.h"
#include "deimos/embody/scripted_operator.h"

namespace deimos::embody {

struct OperatorScript {
  std::string name;
  VirtualPerson person;
  /// The operator with every activity queued.
  std::unique_ptr<ScriptedOperator> op;
};

/// Parses a script. `X_WS` is the stage in the world (where the person's room is: the robot's
/// start); `rate` the tick rate (Hz). Errors name the file and the field:
/// `cup.json: steps[3].hand: expected "left" or "right"`.
Result<OperatorScript> ParseScript(const std::string& json, const std::filesystem::path& source,
                                   const RigidTransform& X_WS, double rate = 90.0);
/// The same from a file.
Result<OperatorScript> LoadScript(const std::filesystem::path& path, const RigidTransform& X_WS, double rate = 90.0);

}  // namespace deimos::embody
