#pragma once
/// @file
/// The shared robot descriptions the tests and benchmarks read (../shared), in one table.

#include <array>

namespace deimos::testing {

struct SharedRobot {
  const char* name;
  const char* path;  ///< below the shared folder
};

inline constexpr std::array<SharedRobot, 7> kSharedRobots{{
    {"pr2", "robots/iai_pr2_description/robots/pr2_calibrated_with_ft2.xml"},
    {"panda", "robots/example-robot-data/robots/panda_description/urdf/panda.urdf"},
    {"ur5", "robots/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"},
    {"baxter", "robots/example-robot-data/robots/baxter_description/urdf/baxter.urdf"},
    {"kinova", "robots/example-robot-data/robots/kinova_description/robots/kinova.urdf"},
    {"tiago_dual", "robots/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf"},
    {"iai_kitchen", "worlds/iai_kitchen/urdf/IAI_kitchen.urdf"},
}};

}  // namespace deimos::testing
