deimos_add_library(kinematics
  SOURCES forward_kinematics.cc kdl_tree.cc chain.cc ik.cc kdl_ik.cc
  DEPS deimos::model ${orocos_kdl_LIBRARIES})
target_include_directories(deimos_kinematics SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS})

deimos_add_test(kinematics_test DEPS deimos::kinematics deimos::testing_alloc)
deimos_add_test(ik_test DEPS deimos::kinematics deimos::testing_alloc)
