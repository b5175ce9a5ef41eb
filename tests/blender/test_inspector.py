"""Render the shape-mode inspector: the mean hand at -3/0/+3 sigma per mode
(rows: modes, columns: -3 sigma, mean, +3 sigma) to samples/inspector.png."""

import os
import time

import bpy
import numpy as np
from mathutils import Vector

from conftest import REPO, call_op
from handshape import binding, scene_build


def _text(label, loc, coll, size=0.018):
    curve = bpy.data.curves.new(label, 'FONT')
    curve.body = label
    curve.size = size
    curve.align_x = 'CENTER'
    obj = bpy.data.objects.new("label " + label, curve)
    obj.location = loc
    coll.objects.link(obj)
    return obj


def build_inspector(hand, spacing=(0.16, 0.24)):
    """Duplicates of `hand` with each mode at -1/0/+1 (= -3/0/+3 sigma); returns
    the objects and a camera framing them all."""
    coll = scene_build.ensure_collection("Handshape inspector")
    keys = [k.name for k in scene_build.mode_keys(hand)]
    objs = []
    for r, kname in enumerate(keys):
        for c, v in enumerate((-1.0, 0.0, 1.0)):
            dup = hand.copy()
            dup.data = hand.data.copy()
            dup.parent = None
            for m in list(dup.modifiers):
                if m.type == 'ARMATURE':
                    dup.modifiers.remove(m)
            for kb in scene_build.mode_keys(dup):
                kb.value = v if kb.name == kname else 0.0
            dup.location = (c * spacing[0], -r * spacing[1], 0.0)
            dup.name = "%s %+d sigma" % (kname, int(3 * v))
            coll.objects.link(dup)
            objs.append(dup)
        _text(kname.replace("_", " "), (-0.12, -r * spacing[1] + 0.09, 0), coll)
    for c, lab in enumerate(("-3 sigma", "mean", "+3 sigma")):
        _text(lab, (c * spacing[0], 0.22, 0), coll)
    hand.hide_render = True
    if hand.parent:
        hand.parent.hide_render = True
    # orthographic camera from above (+Z: the back of the hand), framing everything
    bpy.context.view_layer.update()
    pts = np.array([(o.matrix_world @ Vector(b))[:] for o in coll.objects for b in o.bound_box])
    lo, hi = pts.min(0), pts.max(0)
    centre = (lo + hi) / 2
    cam_data = bpy.data.cameras.new("inspector camera")
    cam_data.type = 'ORTHO'
    w, h = hi[0] - lo[0], hi[1] - lo[1]
    scene = bpy.context.scene
    scene.render.resolution_x = 900
    scene.render.resolution_y = int(900 * (h / w)) if w > 0 else 900
    cam_data.ortho_scale = max(w, h) * 1.08
    cam = bpy.data.objects.new("inspector camera", cam_data)
    cam.location = (centre[0], centre[1], 1.0)
    coll.objects.link(cam)
    scene.camera = cam
    return objs, cam


def render(path):
    scene = bpy.context.scene
    scene.render.engine = 'BLENDER_WORKBENCH'
    shading = scene.display.shading
    shading.light = 'STUDIO'
    shading.color_type = 'SINGLE'
    shading.single_color = (0.80, 0.60, 0.50)
    shading.show_cavity = True
    scene.display.render_aa = '8'
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.9, 0.9, 0.92)
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = 'PNG'
    scene.render.image_settings.color_mode = 'RGB'
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def test_render_inspector(clean_scene, tmp_path):
    # a model with 3 non-trivial modes, learned quickly from 8 subjects
    folder = str(tmp_path / "ds8")
    binding.synth_dataset(folder, subjects=8, frames_per_subject=1, seed=3, clean=True)
    hsm = str(tmp_path / "k4.hsm")
    with binding.Dataset.open(folder) as ds:
        with binding.learn(ds, components=4, iterations=5, rounds=1, max_points=300) as m:
            m.save(hsm)
            sigma = m.beta_sigma()
    assert (sigma[1:] > 0).all()

    t0 = time.perf_counter()
    res, err = call_op(bpy.ops.handshape.load_model, filepath=hsm)
    assert res == {'FINISHED'}, err
    hand = bpy.data.objects[bpy.context.scene.handshape.hand_object]
    objs, cam = build_inspector(hand)
    t_build = time.perf_counter() - t0
    assert len(objs) == 9
    # the -3 and +3 sigma copies really differ from the mean
    dg = bpy.context.evaluated_depsgraph_get()
    co = [np.array([v.co[:] for v in o.evaluated_get(dg).to_mesh().vertices]) for o in objs[:3]]
    assert np.abs(co[0] - co[1]).max() > 1e-3 and np.abs(co[2] - co[1]).max() > 1e-3

    out = os.path.join(REPO, "samples", "inspector.png")
    t1 = time.perf_counter()
    render(out)
    t_render = time.perf_counter() - t1
    print("\ninspector: load model + build grid %.2f s, render %.2f s" % (t_build, t_render))
    assert os.path.getsize(out) > 1000
    img = bpy.data.images.load(out)
    px = np.array(img.pixels[:]).reshape(-1, img.channels)[:, :3]
    assert img.size[0] == 900
    # not a single colour: background plus a good share of hand pixels
    bg = px[0]
    differs = np.abs(px - bg).max(axis=1) > 0.05
    assert 0.05 < differs.mean() < 0.9, differs.mean()
    assert px.std(axis=0).max() > 0.05
