deimos_add_library(server
  SOURCES session.cc
  DEPS deimos::embody deimos::sim deimos::rig
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

deimos_add_test(session_test DEPS deimos::server)
