find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
pkg_check_modules(LIBBSON REQUIRED IMPORTED_TARGET GLOBAL libbson-1.0)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)

deimos_add_library(record
  SOURCES codec.cc store.cc leaderboard.cc sqlite_store.cc postgres_store.cc recorder.cc pick_and_place.cc ontology.cc neem.cc hdf5.cc jsonl.cc
  DEPS deimos::common nlohmann_json::nlohmann_json
  PRIVATE_DEPS SQLite::SQLite3 PkgConfig::LIBPQ PkgConfig::LIBBSON PkgConfig::HDF5 Threads::Threads)

# Its tests stop and start the "outage" PostgreSQL cluster: one at a time.
deimos_add_test(record_test DEPS deimos::record SQLite::SQLite3 LOCK postgres_outage)
