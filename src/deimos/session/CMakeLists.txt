# One robot in one world: the tick (command -> embody -> sim -> record), world loading, the
# recorder adapter. No networking: this target links neither Beast nor OpenSSL.
deimos_add_library(session
  SOURCES session.cc recording.cc tick.cc demonstrations.cc task_judge.cc task_card.cc catalog.cc
  DEPS deimos::embody deimos::sim deimos::rig deimos::record
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

deimos_add_test(session_test DEPS deimos::session deimos::testing_alloc nlohmann_json::nlohmann_json)
deimos_add_test(recording_test DEPS deimos::session deimos::record nlohmann_json::nlohmann_json)
target_compile_definitions(recording_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(recording_test deimos)
deimos_add_test(export_test DEPS deimos::session deimos::record PkgConfig::LIBBSON nlohmann_json::nlohmann_json)
