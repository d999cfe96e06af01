#include "deimos/common/testing.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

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

CommandResult RunCommand(const std::string& command) {
  static int counter = 0;
  const std::filesystem::path err_file = std::filesystem::temp_directory_path() /
                                         ("deimos_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + ".err");
  CommandResult result;
  FILE* pipe = popen((command + " 2>" + err_file.string()).c_str(), "r");
  if (!pipe) return result;
  char buf[65536];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) result.out.append(buf, n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  std::stringstream text;
  text << in.rdbuf();
  result.err = text.str();
  std::filesystem::remove(err_file);
  return result;
}

}  // namespace deimos::testing
