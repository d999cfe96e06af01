deimos_add_library(model
  SOURCES robot_model.cc resource_resolver.cc topology.cc urdf_loader.cc
  DEPS deimos::common
  PRIVATE_DEPS tinyxml2::tinyxml2 ${urdfdom_LIBRARIES})
target_include_directories(deimos_model SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})

if(DEIMOS_FUZZ_ONLY)
  deimos_add_fuzzer(fuzz_urdf_loader SOURCES fuzz/fuzz_urdf_loader.cc DEPS deimos::model)
  return()
endif()

deimos_add_test(model_test DEPS deimos::model)
deimos_add_test(model_shared_test DEPS deimos::model)
