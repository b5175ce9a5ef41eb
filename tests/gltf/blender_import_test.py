"""blender_import_test.py — import exported glTF files in the real (headless)
Blender and check that they are a working rig.

    blender -b --factory-startup --python-exit-code 1 \
        --python tests/gltf/blender_import_test.py -- FILE.glb [FILE.gltf ...] \
        [--targets NAME,NAME,...] [--animation]

For each file, in a fresh empty scene: exactly one armature with the 25 WebXR
bones (names and parents), one mesh with an Armature modifier on that armature
(or parented to it) and 25 vertex groups named as the bones; every vertex in
at most 4 groups with weights summing to 1; rotating
index-finger-phalanx-intermediate in pose mode moves vertices of the index
finger only (the evaluated mesh before/after: every moved vertex is weighted
to that bone or one of its descendants, and some vertices move by > 5 mm);
morph targets import as shape keys named as --targets says (if given);
with --animation, an action exists and posing at its middle frame moves the
mesh. Exits 1 (through --python-exit-code) on any failure.
"""
import sys

import numpy as np

if "bool" not in vars(np):  # Blender 3.4's importer uses np.bool (gone in numpy 1.24); vars(): no warning
    np.bool = bool

import bpy  # noqa: E402
import mathutils  # noqa: E402

JOINTS = [
    "wrist",
    "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip",
]
for f in ("index", "middle", "ring", "pinky"):
    JOINTS += [f"{f}-finger-metacarpal", f"{f}-finger-phalanx-proximal", f"{f}-finger-phalanx-intermediate",
               f"{f}-finger-phalanx-distal", f"{f}-finger-tip"]
PARENT = {"wrist": None}
for i, name in enumerate(JOINTS[1:], start=1):
    digit_start = 1 if i < 5 else 5 + 5 * ((i - 5) // 5)
    PARENT[name] = "wrist" if i == digit_start else JOINTS[i - 1]


def args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    files, targets, anim = [], None, False
    i = 0
    while i < len(argv):
        if argv[i] == "--targets":
            targets = [t for t in argv[i + 1].split(",") if t]
            i += 2
        elif argv[i] == "--animation":
            anim = True
            i += 1
        else:
            files.append(argv[i])
            i += 1
    return files, targets, anim


def evaluated_positions(obj):
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    mw = np.array(ev.matrix_world)
    ev.to_mesh_clear()
    co = co.reshape(-1, 3)
    return co @ mw[:3, :3].T + mw[:3, 3]


def check_file(path, targets, anim):
    errors = []
    bpy.ops.wm.read_homefile(use_empty=True)
    res = bpy.ops.import_scene.gltf(filepath=path)
    if res != {"FINISHED"}:
        return [f"import returned {res}"]
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    if len(arms) != 1:
        return [f"{len(arms)} armatures, want 1"]
    if len(meshes) != 1:
        return [f"{len(meshes)} meshes, want 1"]
    arm, mesh = arms[0], meshes[0]
    bones = arm.data.bones
    names = sorted(b.name for b in bones)
    if names != sorted(JOINTS):
        errors.append(f"bones {names} are not the 25 WebXR joints")
    for b in bones:
        want = PARENT.get(b.name)
        have = b.parent.name if b.parent else None
        if have != want:
            errors.append(f"bone {b.name}: parent {have}, want {want}")
    mods = [m for m in mesh.modifiers if m.type == "ARMATURE"]
    if not ((mods and mods[0].object == arm) or mesh.parent == arm):
        errors.append("mesh has no Armature modifier on the armature and is not parented to it")
    groups = {g.index: g.name for g in mesh.vertex_groups}
    if sorted(groups.values()) != sorted(JOINTS):
        errors.append(f"vertex groups {sorted(groups.values())} are not the 25 joints")
    me = mesh.data
    bad_count = bad_sum = 0
    for v in me.vertices:
        ws = [g.weight for g in v.groups if g.weight > 0]
        if len(ws) > 4:
            bad_count += 1
        if abs(sum(ws) - 1) > 1e-4:
            bad_sum += 1
    if bad_count:
        errors.append(f"{bad_count} vertices in more than 4 groups")
    if bad_sum:
        errors.append(f"{bad_sum} vertices whose weights do not sum to 1")

    # shape keys
    keys = [k.name for k in me.shape_keys.key_blocks] if me.shape_keys else []
    if targets is not None:
        have = [k for k in keys if k != "Basis"]
        if have != targets:
            errors.append(f"shape keys {have}, want {targets}")

    # each shape key moves the mesh when set to 1
    if me.shape_keys:
        base = evaluated_positions(mesh)
        for kb in me.shape_keys.key_blocks[1:]:
            kb.value = 1.0
            bpy.context.view_layer.update()
            d = np.linalg.norm(evaluated_positions(mesh) - base, axis=1).max()
            kb.value = 0.0
            if d < 1e-4:
                errors.append(f"shape key {kb.name} moves the mesh by only {d * 1000:.3f} mm")
        bpy.context.view_layer.update()

    # rest pose: no action applied
    if arm.animation_data:
        arm.animation_data.action = None
    for pb in arm.pose.bones:
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = (1, 0, 0, 0)
        pb.location = (0, 0, 0)
        pb.scale = (1, 1, 1)
    bpy.context.view_layer.update()
    before = evaluated_positions(mesh)

    # pose mode: bend the index finger's middle joint
    bone = "index-finger-phalanx-intermediate"
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="POSE")
    pb = arm.pose.bones[bone]
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = mathutils.Quaternion((1, 0, 0), 1.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.context.view_layer.update()
    after = evaluated_positions(mesh)
    moved = np.linalg.norm(after - before, axis=1)
    finger = {bone, "index-finger-phalanx-distal", "index-finger-tip"}
    finger_idx = {i for i, n in groups.items() if n in finger}
    outside = 0
    for v in me.vertices:
        if moved[v.index] > 1e-6 and not any(g.group in finger_idx and g.weight > 0 for g in v.groups):
            outside += 1
    if outside:
        errors.append(f"rotating {bone} moved {outside} vertices not weighted to the index finger")
    nmoved = int((moved > 0.005).sum())
    if nmoved < 20:
        errors.append(f"rotating {bone} moved only {nmoved} vertices by > 5 mm")
    pb.rotation_quaternion = (1, 0, 0, 0)

    if anim:
        acts = list(bpy.data.actions)
        if not acts:
            errors.append("no action imported")
        else:
            act = acts[0]
            if not arm.animation_data:
                arm.animation_data_create()
            arm.animation_data.action = act
            f0, f1 = act.frame_range
            bpy.context.scene.frame_set(int(round((f0 + f1) / 3)))  # about the fist
            bpy.context.view_layer.update()
            posed = evaluated_positions(mesh)
            d = np.linalg.norm(posed - before, axis=1).max()
            if d < 0.01:
                errors.append(f"the animation moves the mesh by only {d * 1000:.1f} mm")
            print(f"  animation '{act.name}': frames {f0:g}..{f1:g}, max displacement at 1/3: {d * 1000:.1f} mm")
    print(f"  {path}: bones {len(bones)}, vertices {len(me.vertices)}, groups {len(groups)}, shape keys "
          f"{len(keys)}, index bend moved {nmoved} vertices (max {moved.max() * 1000:.1f} mm)")
    return errors


def main():
    files, targets, anim = args()
    if not files:
        print("usage: blender -b --factory-startup --python-exit-code 1 --python blender_import_test.py -- FILE...")
        sys.exit(2)
    failed = 0
    for f in files:
        errs = check_file(f, targets, anim)
        for e in errs:
            print(f"  FAIL {f}: {e}")
        print(f"{'ok' if not errs else 'FAILED'}: {f}")
        failed += bool(errs)
    if failed:
        raise SystemExit(1)


main()
