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

namespace {
std::string PostgresScript() { return (SourceDir() / "scripts/postgres").string(); }
}  // namespace

bool StartPostgres(const std::string& cluster) { return RunCommand(PostgresScript() + " start " + cluster).exit_code == 0; }
bool StopPostgres(const std::string& cluster) { return RunCommand(PostgresScript() + " stop " + cluster).exit_code == 0; }

std::string PostgresDatabase(const std::string& cluster, const std::string& database) {
  const CommandResult start = RunCommand(PostgresScript() + " start " + cluster);
  std::string url = start.out;
  while (!url.empty() && (url.back() == '\n' || url.back() == ' ')) url.pop_back();
  if (start.exit_code != 0 || url.empty()) {
    ADD_FAILURE() << "no PostgreSQL server for the test (scripts/postgres start " << cluster << "): " << start.err;
    return "";
  }
  const CommandResult create = RunCommand("psql '" + url + "' -qAt -c 'DROP DATABASE IF EXISTS " + database +
                                          " WITH (FORCE)' -c 'CREATE DATABASE " + database + "'");
  if (create.exit_code != 0) {
    ADD_FAILURE() << "cannot create database " << database << " in " << url << ": " << create.err;
    return "";
  }
  const size_t slash = url.find("/deimos?");
  return url.substr(0, slash) + "/" + database + url.substr(slash + 7);
}

std::string StoreFor(const std::string& backend, const std::string& name) {
  if (backend == "sqlite") return (TempDir(name) / "episodes.db").string();
  return PostgresDatabase("main", "t_" + name + "_" + std::to_string(::getpid()));
}

}  // namespace deimos::testing
