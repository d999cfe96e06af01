deimos_add_library(common
  SOURCES diagnostics.cc transform.cc
  DEPS Eigen3::Eigen)

if(DEIMOS_BUILD_TESTS AND NOT DEIMOS_FUZZ_ONLY)
  add_library(deimos_testing STATIC testing.cc)
  add_library(deimos::testing ALIAS deimos_testing)
  target_link_libraries(deimos_testing PUBLIC deimos::common GTest::gtest)
  target_compile_definitions(deimos_testing PRIVATE DEIMOS_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
  deimos_add_test(common_test DEPS deimos::common)
endif()
