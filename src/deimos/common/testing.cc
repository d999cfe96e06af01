#include "deimos/common/testing.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

namespace deimos::testing {

std::filesystem::path SourceDir() {
  const char* env = std::getenv("DEIMOS_SOURCE_DIR");
  return env ? std::filesystem::path(env) : std::filesystem::path(DEIMOS_SOURCE_DIR_DEFAULT);
}

std::filesystem::path SharedDir() {
  const char* env = std::getenv("DEIMOS_SHARED_DIR");
  std::filesystem::path dir = env ? std::filesystem::path(env) : SourceDir().parent_path() / "shared";
  if (!std::filesystem::is_directory(dir / "robots")) {
    ADD_FAILURE() << "shared data not found at " << dir << " (set DEIMOS_SHARED_DIR)";
  }
  return std::filesystem::weakly_canonical(dir);
}

std::filesystem::path TempDir(const std::string& name) {
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              ("deimos_test_" + std::to_string(getpid()) + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace deimos::testing
