"""The shape-mode inspector (handshape.build_inspector): the mean hand at
-3/0/+3 sigma per mode (rows: modes, columns: -3 sigma, mean, +3 sigma), timed
with the model load (target <= 1 s), rendered to a PNG that is checked (and
written to samples/inspector.png with HS_UPDATE_SAMPLES=1)."""

import os
import time

import bpy
import numpy as np
from mathutils import Vector

from conftest import REPO, call_op
from handshape import binding, scene_build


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

    # load the model + build the grid, each through its operator (bpy.ops runs a
    # depsgraph update after each, so the timing includes evaluating every object)
    bpy.context.scene.render.resolution_x = 900  # the grid operator sets the height
    bpy.context.scene.render.resolution_percentage = 100
    t0 = time.perf_counter()
    res, err = call_op(bpy.ops.handshape.load_model, filepath=hsm)
    assert res == {'FINISHED'}, err
    t_load = time.perf_counter() - t0
    res, err = call_op(bpy.ops.handshape.build_inspector)
    assert res == {'FINISHED'}, err
    t_build = time.perf_counter() - t0
    print("\ninspector: load model + build grid %.2f s (load %.2f s)" % (t_build, t_load))
    assert t_build <= 1.0, "load model + build the inspector took %.2f s (target 1 s)" % t_build
    hand = bpy.data.objects[bpy.context.scene.handshape.hand_object]
    coll = bpy.data.collections[scene_build.INSPECTOR_COLLECTION]
    objs = [o for o in coll.objects if o.type == 'MESH']
    assert len(objs) == 9
    cam = bpy.context.scene.camera
    assert cam is not None and cam.name in coll.objects and cam.data.type == 'ORTHO'
    # the -3 and +3 sigma copies really differ from the mean
    dg = bpy.context.evaluated_depsgraph_get()
    co = [np.array([v.co[:] for v in o.evaluated_get(dg).to_mesh().vertices]) for o in objs[:3]]
    assert np.abs(co[0] - co[1]).max() > 1e-3 and np.abs(co[2] - co[1]).max() > 1e-3
    # the source hand lies outside the camera's frame (the grid is beside it)
    r = bpy.context.scene.render
    half = cam.data.ortho_scale / 2 * r.resolution_x / max(r.resolution_x, r.resolution_y)
    hand_x = max((hand.matrix_world @ Vector(b)).x for b in hand.bound_box)
    assert hand_x < cam.location.x - half
    # building again replaces the grid
    res, err = call_op(bpy.ops.handshape.build_inspector)
    assert res == {'FINISHED'}, err
    assert len([o for o in coll.objects if o.type == 'MESH']) == 9
    assert len([o for o in coll.objects if o.type == 'CAMERA']) == 1

    # the shipped picture is refreshed on request (HS_UPDATE_SAMPLES=1), so the
    # test command leaves the source tree as it found it
    out = (os.path.join(REPO, "samples", "inspector.png") if os.environ.get("HS_UPDATE_SAMPLES")
           else str(tmp_path / "inspector.png"))
    t1 = time.perf_counter()
    render(out)
    t_render = time.perf_counter() - t1
    print("inspector: render %.2f s" % t_render)
    assert os.path.getsize(out) > 1000
    img = bpy.data.images.load(out)
    px = np.array(img.pixels[:]).reshape(-1, img.channels)[:, :3]
    assert img.size[0] == 900
    # not a single colour: background plus a good share of hand pixels
    bg = px[0]
    differs = np.abs(px - bg).max(axis=1) > 0.05
    assert 0.05 < differs.mean() < 0.9, differs.mean()
    assert px.std(axis=0).max() > 0.05
