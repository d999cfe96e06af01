deimos_add_library(embody
  SOURCES profile.cc mapping.cc scripted_operator.cc script.cc
  DEPS deimos::kinematics
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

deimos_add_test(embody_test DEPS deimos::embody deimos::testing_alloc)
