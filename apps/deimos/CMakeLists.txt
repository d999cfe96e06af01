add_executable(deimos
  main.cc cli_common.cc inspect_command.cc profile_command.cc simplify_command.cc export_command.cc bench_command.cc bench_model.cc
  bench_ik.cc bench_export.cc bench_embody.cc sim_command.cc bench_sim.cc serve_command.cc bench_serve.cc bench_rooms.cc episodes_command.cc bench_record.cc learn_command.cc eval_command.cc eval_worlds.cc eval_report.cc world_command.cc)
target_link_libraries(deimos PRIVATE deimos::kinematics deimos::rig deimos::embody deimos::server deimos::session deimos::record deimos::learn deimos::act CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(deimos PRIVATE DEIMOS_VERSION="${PROJECT_VERSION}" DEIMOS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(deimos PRIVATE -Wall -Wextra)

if(DEIMOS_BUILD_TESTS)
  deimos_add_test(cli_test DEPS nlohmann_json::nlohmann_json)
  target_compile_definitions(cli_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
  add_dependencies(cli_test deimos)
endif()
