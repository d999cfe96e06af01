deimos_add_library(rig
  SOURCES mesh_import.cc simplify.cc decimate.cc tessellate.cc gltf_export.cc collisions.cc
  DEPS deimos::model
  PRIVATE_DEPS deimos::kinematics assimp::assimp tinyxml2::tinyxml2 TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer)

deimos_add_test(rig_test DEPS deimos::rig deimos::kinematics)
deimos_add_test(collisions_test DEPS deimos::rig)
deimos_add_test(gltf_export_test DEPS deimos::rig deimos::kinematics TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
deimos_add_test(blender_test DEPS deimos::kinematics nlohmann_json::nlohmann_json)
target_compile_definitions(blender_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(blender_test deimos)
