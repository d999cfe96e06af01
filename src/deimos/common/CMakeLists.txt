deimos_add_library(common
  SOURCES diagnostics.cc transform.cc
  DEPS Eigen3::Eigen)

if(DEIMOS_BUILD_TESTS AND NOT DEIMOS_FUZZ_ONLY)
  add_library(deimos_testing STATIC testing.cc)
  add_library(deimos::testing ALIAS deimos_testing)
  target_link_libraries(deimos_testing PUBLIC deimos::common GTest::gtest)
  target_compile_definitions(deimos_testing PRIVATE DEIMOS_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
  # Linked only into tests that count allocations (it replaces the global operator new).
  add_library(deimos_testing_alloc STATIC testing_alloc.cc)
  add_library(deimos::testing_alloc ALIAS deimos_testing_alloc)
  target_include_directories(deimos_testing_alloc PUBLIC ${PROJECT_SOURCE_DIR}/src)
  deimos_add_test(common_test DEPS deimos::common)
endif()
