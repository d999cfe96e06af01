# Episodes -> a skill model (where to stand, how to grasp, where to put), per object class.
if(DEIMOS_FUZZ_ONLY)
  deimos_add_fuzzer(fuzz_skills SOURCES fuzz/fuzz_skills.cc skill_model.cc DEPS deimos::common nlohmann_json::nlohmann_json)
  return()
endif()

deimos_add_library(learn
  SOURCES skill_model.cc learner.cc
  DEPS deimos::kinematics deimos::record deimos::sim
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
