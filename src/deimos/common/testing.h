#pragma once
/// @file
/// Helpers for the GoogleTest suite (not part of the library API).

#include <filesystem>
#include <string>

namespace deimos::testing {

/// The repository root (DEIMOS_SOURCE_DIR, set by CTest).
std::filesystem::path SourceDir();

/// `../shared` beside the repository (or DEIMOS_SHARED_DIR). Fails the calling test with a
/// clear message when it is missing, because the real-data tests must not pass vacuously.
std::filesystem::path SharedDir();

/// A fresh empty temporary folder for one test, removed by the OS's tmp cleaning.
std::filesystem::path TempDir(const std::string& name);

/// What a shell command printed and how it ended.
struct CommandResult {
  int exit_code = -1;  ///< -1 if it did not exit normally
  std::string out;     ///< standard output
  std::string err;     ///< standard error
};

/// Runs `command` with /bin/sh and waits for it.
CommandResult RunCommand(const std::string& command);

/// A real PostgreSQL server for the store tests: `scripts/postgres start CLUSTER` (a cluster of
/// its own in /tmp, started if it is not running), then a new empty database `database` in it
/// (dropped first if it exists). Returns its URL; fails the calling test (and returns "") if
/// there is no server to start.
std::string PostgresDatabase(const std::string& cluster, const std::string& database);
/// Where a store test of `backend` ("sqlite" or "postgresql") records: a new SQLite file in
/// TempDir(name), or a new database t_<name>_<pid> in the "main" cluster ("" if it has none).
std::string StoreFor(const std::string& backend, const std::string& name);
/// Stops or starts a cluster that PostgresDatabase() made (to test outages).
bool StopPostgres(const std::string& cluster);
bool StartPostgres(const std::string& cluster);

}  // namespace deimos::testing
