"""Render a hand mesh (OBJ) in three views side by side: dorsal, palmar, radial side.

Headless Blender (3.4):
    blender -b --factory-startup --python-exit-code 1 --python tools/render_mesh.py -- \
        in.obj out.png [--joints joints.txt] [--wire] [--levels 2]

The OBJ (or a PLY with vertex colours) is read in the model frame (metres, +Y towards the fingers, +Z dorsal).
A Subdivision Surface modifier smooths the control mesh (Catmull-Clark on
triangles: a preview, not the Loop limit). --wire overlays the control mesh
edges. Joints (x y z per line) are drawn as small spheres.
"""
import argparse
import os
import sys
import tempfile

import bpy
import numpy as np
from mathutils import Vector


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("obj")
    ap.add_argument("png")
    ap.add_argument("--joints", default=None)
    ap.add_argument("--wire", action="store_true")
    ap.add_argument("--levels", type=int, default=2)
    ap.add_argument("--size", type=int, default=700, help="height of each view in pixels")
    return ap.parse_args(argv)


def material(name, rgba, rough=0.5):
    m = bpy.data.materials.new(name)
    m.diffuse_color = rgba
    m.roughness = rough
    return m


def main():
    a = parse_args()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    colored = a.obj.lower().endswith(".ply")
    if colored:  # a PLY with vertex colours (e.g. skinning regions): shown with them
        bpy.ops.import_mesh.ply(filepath=a.obj)
    else:
        bpy.ops.import_scene.obj(filepath=a.obj, axis_forward="Y", axis_up="Z", split_mode="OFF")
    hand = [o for o in scene.objects if o.type == "MESH"][0]
    for p in hand.data.polygons:
        p.use_smooth = True
    hand.data.materials.clear()
    hand.data.materials.append(material("skin", (0.87, 0.66, 0.55, 1.0)))
    mod = hand.modifiers.new("subsurf", "SUBSURF")
    mod.levels = a.levels
    mod.render_levels = a.levels
    if a.wire:
        wire = hand.copy()
        wire.data = hand.data.copy()
        wire.modifiers.clear()
        w = wire.modifiers.new("wire", "WIREFRAME")
        w.thickness = 0.0004
        w.use_replace = True
        wire.data.materials.clear()
        wire.data.materials.append(material("wire", (0.25, 0.12, 0.08, 1.0)))
        scene.collection.objects.link(wire)
    if a.joints and os.path.exists(a.joints):
        jm = material("joint", (0.1, 0.35, 0.9, 1.0))
        for line in open(a.joints):
            # "x y z" or the CLI's "name x y z parent"
            tok = line.split()
            if tok and not tok[0].lstrip("+-").replace(".", "", 1).isdigit():
                tok = tok[1:]
            try:
                xyz = [float(t) for t in tok[:3]]
            except ValueError:
                continue
            if len(xyz) < 3:
                continue
            bpy.ops.mesh.primitive_uv_sphere_add(radius=0.003, location=xyz, segments=12, ring_count=8)
            s = bpy.context.active_object
            s.data.materials.append(jm)
            s.show_in_front = True

    # bounds of the hand
    pts = np.array([hand.matrix_world @ v.co for v in hand.data.vertices])
    lo, hi = pts.min(0), pts.max(0)
    c = 0.5 * (lo + hi)
    ext = hi - lo

    scene.render.engine = "BLENDER_WORKBENCH"
    sh = scene.display.shading
    sh.light = "STUDIO"
    sh.color_type = "VERTEX" if colored else "MATERIAL"
    sh.show_cavity = True
    sh.cavity_type = "WORLD"
    sh.show_specular_highlight = True
    sh.show_xray = False
    scene.display.render_aa = "8"
    scene.render.film_transparent = False
    scene.world = bpy.data.worlds.new("w")
    sh.background_type = "VIEWPORT" if hasattr(sh, "background_type") else sh.background_type
    scene.view_settings.view_transform = "Standard"

    cam_data = bpy.data.cameras.new("cam")
    cam_data.type = "ORTHO"
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam

    H = a.size
    views = [
        ("dorsal", Vector((c[0], c[1], hi[2] + 0.5)), (0.0, 0.0, 0.0), max(ext[1], ext[0] * H / (0.75 * H))),
        ("palmar", Vector((c[0], c[1], lo[2] - 0.5)), (0.0, np.pi, 0.0), max(ext[1], ext[0] * H / (0.75 * H))),
        ("side", Vector((lo[0] - 0.5, c[1], c[2])), (0.0, -np.pi / 2, 0.0), ext[1]),
    ]
    tiles = []
    tmpdir = tempfile.mkdtemp()
    for name, loc, rot, span in views:
        cam.location = loc
        cam.rotation_euler = rot
        cam_data.ortho_scale = span * 1.08
        W = int(0.75 * H) if name != "side" else int(0.45 * H)
        if name == "side":
            cam_data.ortho_scale = span * 1.08
        scene.render.resolution_x = W
        scene.render.resolution_y = H
        scene.render.resolution_percentage = 100
        # portrait frame: ortho_scale applies to the larger dimension (height)
        path = os.path.join(tmpdir, name + ".png")
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(path)
        px = np.array(img.pixels[:], dtype=np.float32).reshape(img.size[1], img.size[0], 4)
        tiles.append(px)
        bpy.data.images.remove(img)
    out = np.concatenate(tiles, axis=1)
    hgt, wid = out.shape[:2]
    res = bpy.data.images.new("views", width=wid, height=hgt, alpha=True)
    res.pixels = out.ravel().tolist()
    res.filepath_raw = a.png
    res.file_format = "PNG"
    res.save()
    print("wrote", a.png, wid, "x", hgt)


main()
