# deimos_add_library(NAME SOURCES ... DEPS ...): target deimos_NAME, alias deimos::NAME.
function(deimos_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(deimos_${name} STATIC ${ARG_SOURCES})
  add_library(deimos::${name} ALIAS deimos_${name})
  target_include_directories(deimos_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(deimos_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_options(deimos_${name} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

# deimos_add_test(NAME [SOURCES ...] DEPS ... [LOCK name]): one GoogleTest binary from
# test/NAME.cc, registered with CTest. Tests find shared data through DEIMOS_SOURCE_DIR. LOCK: a
# CTest resource lock held by each of its tests (tests that stop a shared server).
function(deimos_add_test name)
  if(NOT DEIMOS_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "LOCK" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    set(ARG_SOURCES test/${name}.cc)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} deimos::testing GTest::gtest_main)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  include(GoogleTest)
  set(lock)
  if(ARG_LOCK)
    set(lock RESOURCE_LOCK ${ARG_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "DEIMOS_SOURCE_DIR=${PROJECT_SOURCE_DIR}" ${lock})
endfunction()

# deimos_add_fuzzer(NAME SOURCES ... DEPS ...): a libFuzzer binary (only in a DEIMOS_FUZZ_ONLY
# clang build). The sources may include a module's own files, so that a target links only what
# the parser it fuzzes needs.
function(deimos_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_definitions(${name} PRIVATE DEIMOS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()
