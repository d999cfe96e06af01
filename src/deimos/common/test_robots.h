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

/// The arm chains the IK tests and `deimos bench ik` solve.
struct SharedChain {
  const char* name;
  int robot;  ///< index into kSharedRobots
  const char* root;
  const char* tip;
};

inline constexpr std::array<SharedChain, 8> kSharedChains{{
    {"pr2_right", 0, "torso_lift_link", "r_wrist_roll_link"},
    {"pr2_left", 0, "torso_lift_link", "l_wrist_roll_link"},
    {"panda", 1, "panda_link0", "panda_link8"},
    {"ur5", 2, "base_link", "ee_link"},
    {"baxter_right", 3, "torso", "right_gripper"},
    {"kinova", 4, "j2s6s200_link_base", "j2s6s200_end_effector"},
    {"tiago_left", 5, "torso_lift_link", "arm_left_tool_link"},
    {"tiago_right", 5, "torso_lift_link", "arm_right_tool_link"},
}};

}  // namespace deimos::testing
