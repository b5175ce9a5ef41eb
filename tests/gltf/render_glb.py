"""render_glb.py — render an exported hand (.glb/.gltf) imported with Blender's
glTF importer, for a look: the hand at rest (left) and the same file posed by
its preview animation at the fist, turned palm up to show the thumb across the
fingers (right, if the file has one), Eevee, 3/4 view from above the back of
the open hand.

    blender -b --factory-startup --python tests/gltf/render_glb.py -- IN.glb OUT.png
"""
import sys

import numpy as np

if "bool" not in vars(np):
    np.bool = bool

import bpy  # noqa: E402
import mathutils  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
src, out = argv[0], argv[1]

bpy.ops.wm.read_homefile(use_empty=True)
scene = bpy.context.scene


def load(offset_x, frame):
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=src)
    new = [o for o in bpy.data.objects if o not in before]
    arm = next((o for o in new if o.type == "ARMATURE"), None)
    for o in new:
        if o.parent is None:
            o.location.x += offset_x
            if frame is not None:  # the fist palm up: its curled fingers and the thumb across them
                o.rotation_mode = "XYZ"
                o.rotation_euler.y += 3.14159265
                o.location.z += 0.02
    if arm and arm.animation_data:
        if frame is None:
            arm.animation_data.action = None
            for pb in arm.pose.bones:
                pb.rotation_quaternion = (1, 0, 0, 0)
        return arm, new
    return arm, new


arm0, objs0 = load(-0.11, None)
has_anim = len(bpy.data.actions) > 0
if has_anim:
    arm1, objs1 = load(0.11, 24)
scene.frame_set(24)
if arm0 and arm0.animation_data:
    arm0.animation_data.action = None
    for pb in arm0.pose.bones:
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = (1, 0, 0, 0)
for o in bpy.data.objects:
    if o.type == "ARMATURE":
        o.hide_render = True

# floor, lights, camera (Blender frame after import: +Y fingers, +Z dorsal)
bpy.ops.mesh.primitive_plane_add(size=2, location=(0, 0.08, -0.035))
floor = bpy.context.active_object
mat = bpy.data.materials.new("floor")
mat.use_nodes = True
mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.35, 0.38, 0.42, 1)
floor.data.materials.append(mat)
bpy.ops.object.light_add(type="AREA", location=(0.15, -0.1, 0.5))
key = bpy.context.active_object
key.data.energy = 6
key.data.size = 0.4
key.rotation_euler = (0.3, 0.25, 0)
bpy.ops.object.light_add(type="SUN", location=(0, 0, 1))
sun = bpy.context.active_object
sun.data.energy = 1.2
sun.rotation_euler = (0.6, -0.4, 0.3)
world = bpy.data.worlds.new("w")
scene.world = world
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.6, 0.65, 0.7, 1)
world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.25

bpy.ops.object.camera_add(location=(0.0, -0.32, 0.42))
cam = bpy.context.active_object
target = mathutils.Vector((0.0, 0.085, 0.0))
cam.rotation_euler = (target - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 42
scene.camera = cam

scene.render.engine = "BLENDER_EEVEE"
scene.eevee.taa_render_samples = 32
scene.render.resolution_x = 1280
scene.render.resolution_y = 800
scene.render.filepath = out
scene.render.image_settings.file_format = "PNG"
bpy.ops.render.render(write_still=True)
print(f"rendered {out}")
