if(DEIMOS_FUZZ_ONLY)
  # The JSON loaders alone (they need only the model module): profiles and operator scripts.
  deimos_add_fuzzer(fuzz_profile SOURCES fuzz/profile/fuzz_profile.cc profile.cc DEPS deimos::model nlohmann_json::nlohmann_json)
  deimos_add_fuzzer(fuzz_script SOURCES fuzz/script/fuzz_script.cc script.cc scripted_operator.cc
                    DEPS deimos::model nlohmann_json::nlohmann_json)
  return()
endif()

deimos_add_library(embody
  SOURCES profile.cc profile_guess.cc mapping.cc reach.cc scripted_operator.cc script.cc
  DEPS deimos::kinematics
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

deimos_add_test(embody_test DEPS deimos::embody deimos::testing_alloc)
deimos_add_test(reach_test DEPS deimos::embody)
deimos_add_test(profile_test DEPS deimos::embody)
