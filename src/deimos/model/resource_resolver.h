#pragma once
/// @file
/// Resolves mesh and texture URIs of a robot description to files on disk.

#include <filesystem>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "deimos/common/result.h"

namespace deimos::model {

/// The package search path: `extra` (e.g. --package-path flags) first, then the entries of
/// DEIMOS_PACKAGE_PATH, then ROS_PACKAGE_PATH (both colon-separated).
std::vector<std::filesystem::path> PackageSearchPath(std::span<const std::filesystem::path> extra = {});

/// `uri` as the ROS resolvers read it, tolerating what they tolerate: white space around it, an
/// upper-case scheme, an empty authority or a missing slash (`package:///NAME/x`,
/// `package:/NAME/x` read as `package://NAME/x`), backslashes as separators. When anything was
/// changed, `odd` (if given) says what, for a warning; otherwise it is cleared.
std::string NormalizeUri(std::string_view uri, std::string* odd = nullptr);

/// Resolves `package://NAME/rest`, `file://path` and plain paths (absolute, or relative to the
/// referring file's folder). A package NAME is a search-path folder named NAME, a folder NAME
/// directly inside one, or any folder below one whose package.xml says <name>NAME</name>
/// (searched to a bounded depth, not descending into packages, as rospack does). When the exact
/// file is missing, a file whose extension differs only in case is accepted (`.STL` for `.stl`).
/// Thread-safe; the package index is built lazily and cached.
class ResourceResolver {
 public:
  explicit ResourceResolver(std::vector<std::filesystem::path> search_path);

  /// Reads `uri` through NormalizeUri() first.
  /// @param base_dir  folder of the file that contains the URI (for relative paths).
  /// @returns the existing file, or a NotFound error saying what was tried.
  Result<std::filesystem::path> Resolve(std::string_view uri, const std::filesystem::path& base_dir) const;

  /// The folder of package `name`, or nullopt.
  std::optional<std::filesystem::path> FindPackage(const std::string& name) const;

  std::span<const std::filesystem::path> search_path() const { return search_path_; }

 private:
  void IndexOnce() const;

  std::vector<std::filesystem::path> search_path_;
  mutable std::once_flag indexed_;
  mutable std::unordered_map<std::string, std::filesystem::path> packages_;  // from package.xml
};

/// `path` if it exists; otherwise a sibling whose name differs only in the case of its
/// extension; otherwise nullopt.
std::optional<std::filesystem::path> FindWithExtensionCase(const std::filesystem::path& path);

}  // namespace deimos::model
