cmake_minimum_required(VERSION 3.25)
project(deimos VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(DEIMOS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DEIMOS_FUZZ_ONLY "Build only the libFuzzer targets (needs clang)" OFF)
set(DEIMOS_FUZZER_DIR "" CACHE PATH "Folder holding the fuzz binaries built by a clang build (adds the fuzz tests)")
set(DEIMOS_FUZZ_SECONDS 60 CACHE STRING "How long each fuzz test runs")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(DeimosHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tinyxml2 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)

if(DEIMOS_FUZZ_ONLY)
  set(DEIMOS_BUILD_TESTS OFF)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  find_package(nlohmann_json REQUIRED)
  add_subdirectory(src/deimos/common)
  add_subdirectory(src/deimos/model)
  add_subdirectory(src/deimos/embody)
  add_subdirectory(src/deimos/sim)
  add_subdirectory(src/deimos/learn)
  add_subdirectory(src/deimos/server)
  return()
endif()

find_package(orocos_kdl REQUIRED)
find_package(assimp REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(mujoco REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
# OMPL 1.5 (Debian's libompl-dev) exports variables, not a target.
find_package(ompl REQUIRED)
add_library(deimos_ompl INTERFACE)
target_include_directories(deimos_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
# Only libompl itself: its own Boost libraries come with it at run time (their -dev packages
# are not needed).
find_library(DEIMOS_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} REQUIRED)
target_link_libraries(deimos_ompl INTERFACE ${DEIMOS_OMPL_LIBRARY})
add_library(ompl::ompl ALIAS deimos_ompl)

if(DEIMOS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_subdirectory(src/deimos/common)
add_subdirectory(src/deimos/model)
add_subdirectory(src/deimos/kinematics)
add_subdirectory(src/deimos/rig)
add_subdirectory(src/deimos/embody)
add_subdirectory(src/deimos/sim)
add_subdirectory(src/deimos/record)
add_subdirectory(src/deimos/session)
add_subdirectory(src/deimos/learn)
add_subdirectory(src/deimos/act)
add_subdirectory(src/deimos/server)
add_subdirectory(apps/deimos)

# The fuzz targets are built by a separate clang build (scripts/test does it) and run from here.
# The web client's unit tests (node's test runner: frame conversions, desktop and headset input).
if(DEIMOS_BUILD_TESTS)
  add_test(NAME web_unit_tests COMMAND node ${PROJECT_SOURCE_DIR}/web/test/unit.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
endif()

# Each runs DEIMOS_FUZZ_SECONDS on a scratch copy of its corpus (scripts/run-fuzz).
if(DEIMOS_BUILD_TESTS AND DEIMOS_FUZZER_DIR)
  foreach(target IN ITEMS model/fuzz:fuzz_urdf_loader server/fuzz:fuzz_client_message
                          embody/fuzz/profile:fuzz_profile embody/fuzz/script:fuzz_script sim/fuzz:fuzz_world
                          learn/fuzz:fuzz_skills)
    string(REPLACE ":" ";" parts ${target})
    list(GET parts 0 corpus_dir)
    list(GET parts 1 binary)
    add_test(NAME ${binary}
      COMMAND ${PROJECT_SOURCE_DIR}/scripts/run-fuzz ${DEIMOS_FUZZER_DIR}/${binary}
              ${PROJECT_SOURCE_DIR}/src/deimos/${corpus_dir} ${DEIMOS_FUZZ_SECONDS})
    set_tests_properties(${binary} PROPERTIES TIMEOUT 600)
  endforeach()
endif()
