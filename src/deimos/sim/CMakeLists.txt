if(DEIMOS_FUZZ_ONLY)
  deimos_add_fuzzer(fuzz_world SOURCES fuzz/fuzz_world.cc world.cc DEPS deimos::model nlohmann_json::nlohmann_json)
  return()
endif()

deimos_add_library(sim
  SOURCES world.cc mjcf.cc simulation.cc collision_checker.cc base_path.cc kitchen_generator.cc kitchen_writer.cc
  DEPS deimos::kinematics
  PRIVATE_DEPS mujoco::mujoco nlohmann_json::nlohmann_json)

deimos_add_test(sim_test DEPS deimos::sim)
