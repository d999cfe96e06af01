# blender --background --factory-startup --python scripts/blender_glb_to_fbx.py -- IN.glb OUT.fbx
# Converts a Deimos glb to FBX with Blender's own exporter (assimp's FBX writer produces files
# nobody can read). Used by `deimos export --format fbx`.
import sys

import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF importer still uses the removed alias
import bpy

args = sys.argv[sys.argv.index("--") + 1:]
source, target = args[0], args[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=source)
bpy.ops.export_scene.fbx(filepath=target, use_selection=False, add_leaf_bones=False, bake_anim=False,
                         object_types={"ARMATURE", "MESH", "EMPTY"}, path_mode="COPY", embed_textures=True)
