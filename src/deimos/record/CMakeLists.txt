find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

deimos_add_library(record
  SOURCES store.cc
  DEPS deimos::common
  PRIVATE_DEPS SQLite::SQLite3 nlohmann_json::nlohmann_json Threads::Threads)

deimos_add_test(record_test DEPS deimos::record SQLite::SQLite3)
