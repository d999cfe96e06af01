#pragma once
/// @file
/// Loading URDF into a RobotModel: urdfdom does the parsing, wrapped by a pre-pass that checks
/// what urdfdom does not (XML errors with lines, non-finite numbers, topology, mimic), with
/// urdfdom's console output captured as diagnostics, and mesh/texture URIs resolved.

#include <filesystem>
#include <memory>
#include <string_view>
#include <vector>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/model/robot_model.h"

namespace deimos::model {

struct UrdfLoadOptions {
  /// Where package:// URIs are looked up, in order (see PackageSearchPath()).
  std::vector<std::filesystem::path> package_path;
  /// Missing meshes and textures are errors instead of warnings.
  bool strict = false;
  /// Resolve mesh and texture files (off: URIs are kept, nothing is looked up on disk).
  bool resolve_resources = true;
};

/// Reads and loads `path`. Errors: unreadable file, malformed XML, and every validation failure
/// (the message names the file, line and element); all findings also go to `diagnostics`.
Result<std::shared_ptr<const RobotModel>> LoadUrdfFile(const std::filesystem::path& path,
                                                       const UrdfLoadOptions& options,
                                                       Diagnostics& diagnostics);

/// Loads URDF text. `source` names it in messages and its folder is the base for relative mesh
/// paths (it need not exist).
Result<std::shared_ptr<const RobotModel>> LoadUrdfString(std::string_view xml,
                                                         const std::filesystem::path& source,
                                                         const UrdfLoadOptions& options,
                                                         Diagnostics& diagnostics);

}  // namespace deimos::model
