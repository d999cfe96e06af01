deimos_add_library(sim
  SOURCES world.cc mjcf.cc simulation.cc
  DEPS deimos::kinematics
  PRIVATE_DEPS mujoco::mujoco nlohmann_json::nlohmann_json)

deimos_add_test(sim_test DEPS deimos::sim)
