# blender --background --factory-startup --python blender_check.py -- FILE.(glb|fbx) OUT.json
# What Blender makes of a Deimos export: armatures, bones (name, parent) and every bone's head
# in world coordinates (Blender is z-up like ROS) in the rest pose and in the posed scene.
import json
import sys

import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool
import bpy

args = sys.argv[sys.argv.index("--") + 1:]
source, target = args[0], args[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
if source.endswith(".fbx"):
    bpy.ops.import_scene.fbx(filepath=source)
else:
    bpy.ops.import_scene.gltf(filepath=source)
bpy.context.view_layer.update()
armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
out = {"armatures": len(armatures), "bones": {}}
for arm in armatures:
    for bone in arm.data.bones:
        pose_bone = arm.pose.bones[bone.name]
        out["bones"][bone.name] = {
            "parent": bone.parent.name if bone.parent else None,
            "rest_head": list(arm.matrix_world @ bone.head_local),
            "pose_head": list(arm.matrix_world @ pose_bone.head),
        }
with open(target, "w") as f:
    json.dump(out, f)
