deimos_add_library(rig
  SOURCES mesh_import.cc simplify.cc
  DEPS deimos::model
  PRIVATE_DEPS assimp::assimp tinyxml2::tinyxml2)

deimos_add_test(rig_test DEPS deimos::rig deimos::kinematics)
