# Episodes -> a skill model (where to stand, how to grasp, where to put), per object class.
deimos_add_library(learn
  SOURCES skill_model.cc learner.cc
  DEPS deimos::kinematics deimos::record deimos::sim
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
