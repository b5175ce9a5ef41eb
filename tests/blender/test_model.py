import os

import bpy
import numpy as np
import pytest

from conftest import call_op
from handshape import binding, scene_build

WEBXR = ["wrist", "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal",
         "thumb-tip"] + ["%s-finger-%s" % (f, p) for f in ("index", "middle", "ring", "pinky")
                         for p in ("metacarpal", "phalanx-proximal", "phalanx-intermediate",
                                   "phalanx-distal", "tip")]


def _hand():
    return bpy.data.objects[bpy.context.scene.handshape.hand_object]


def test_template(clean_scene):
    res, err = call_op(bpy.ops.handshape.load_template)
    assert res == {'FINISHED'}, err
    hand = _hand()
    with binding.Model.template() as m:
        assert len(hand.data.vertices) == m.num_vertices
        assert len(hand.data.polygons) == m.num_faces
        mean, joints = m.basis(0)
    co = np.array([v.co[:] for v in hand.data.vertices])
    assert np.allclose(co, mean, atol=1e-6)
    rig = hand.parent
    assert rig.type == 'ARMATURE'
    assert [b.name for b in rig.data.bones] == WEBXR
    assert sorted(g.name for g in hand.vertex_groups) == sorted(WEBXR)
    assert len(hand.vertex_groups) == 25
    for j, b in enumerate(rig.data.bones):
        assert np.allclose(b.head_local[:], joints[j], atol=1e-5)
        assert b.length > 1e-3
    assert rig.data.bones["index-finger-phalanx-proximal"].parent.name == "index-finger-metacarpal"
    assert rig.data.bones["wrist"].parent is None
    mod = [m for m in hand.modifiers if m.type == 'ARMATURE'][0]
    assert mod.object == rig
    assert hand.data.shape_keys is None  # K = 1: no modes
    # every vertex weighted, weights sum to 1
    sums = np.zeros(len(hand.data.vertices))
    for v in hand.data.vertices:
        sums[v.index] = sum(g.weight for g in v.groups)
    assert np.allclose(sums, 1.0, atol=1e-4)
    assert not bpy.ops.handshape.random_shape.poll()
    assert not bpy.ops.handshape.build_inspector.poll()


def test_model_k3(clean_scene, model_k3):
    res, err = call_op(bpy.ops.handshape.load_model, filepath=model_k3)
    assert res == {'FINISHED'}, err
    hand = _hand()
    keys = scene_build.mode_keys(hand)
    assert [k.name for k in keys] == ["mode_2", "mode_3"]
    assert len(hand.data.shape_keys.key_blocks) == 3  # Basis + K-1
    with binding.Model.load(model_k3) as m:
        sigma = m.beta_sigma()
        mean, _ = m.basis(0)
        v2, _ = m.basis(1)
    s2 = 3 * sigma[1] if sigma[1] > 0 else 1.0
    co = np.array([d.co[:] for d in keys[0].data])
    assert np.allclose(co, mean + s2 * v2, atol=1e-5)
    assert keys[0].slider_min == -1.0 and keys[0].slider_max == 1.0
    # shape keys -> beta round trip
    keys[0].value = 0.5
    beta = scene_build.beta_from_shape_keys(hand, 3)
    assert beta[0] == 1.0 and beta[1] == pytest.approx(0.5 * s2)
    assert call_op(bpy.ops.handshape.random_shape, seed=3)[0] == {'FINISHED'}
    assert any(k.value != 0 for k in keys)
    assert all(-1 <= k.value <= 1 for k in keys)
    assert call_op(bpy.ops.handshape.reset_shape)[0] == {'FINISHED'}
    assert all(k.value == 0 for k in keys)
    assert call_op(bpy.ops.handshape.animate_modes, frames_per_mode=20)[0] == {'FINISHED'}
    fc = hand.data.shape_keys.animation_data.action.fcurves
    assert len(fc) == 2
    assert bpy.context.scene.frame_end >= 40
    assert min(k.co[1] for k in fc[0].keyframe_points) == -1.0
    assert max(k.co[1] for k in fc[0].keyframe_points) == 1.0
    # the mode grid: 2 modes x (-3 sigma, mean, +3 sigma), without the hand's
    # armature and animation (the sweep above must not drive the copies)
    assert call_op(bpy.ops.handshape.build_inspector, set_camera=False)[0] == {'FINISHED'}
    coll = bpy.data.collections[scene_build.INSPECTOR_COLLECTION]
    grid = sorted((o for o in coll.objects if o.type == 'MESH'), key=lambda o: o.name)
    assert [o.name for o in grid] == ["mode_2 +0 sigma", "mode_2 +3 sigma", "mode_2 -3 sigma",
                                      "mode_3 +0 sigma", "mode_3 +3 sigma", "mode_3 -3 sigma"]
    bpy.context.scene.frame_set(15)
    for o in grid:
        assert not any(m.type == 'ARMATURE' for m in o.modifiers) and o.parent is None
        assert o.data is not hand.data and o.data.shape_keys.animation_data is None
        want = {"+0": 0.0, "+3": 1.0, "-3": -1.0}[o.name.split()[1]]
        for kb in scene_build.mode_keys(o):
            assert kb.value == (want if kb.name == o.name.split()[0] else 0.0)
    assert bpy.context.scene.camera is None or bpy.context.scene.camera.name not in coll.objects


def test_corrupt_model_cancels(clean_scene, model_k3, tmp_path):
    data = bytearray(open(model_k3, "rb").read())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "corrupt.hsm"
    bad.write_bytes(bytes(data))
    res, err = call_op(bpy.ops.handshape.load_model, filepath=str(bad))
    assert res == {'CANCELLED'} and "corrupt" in err.lower()
    trunc = tmp_path / "trunc.hsm"
    trunc.write_bytes(bytes(data[:100]))
    res, err = call_op(bpy.ops.handshape.load_model, filepath=str(trunc))
    assert res == {'CANCELLED'} and err
    res, err = call_op(bpy.ops.handshape.load_model, filepath=str(tmp_path / "absent.hsm"))
    assert res == {'CANCELLED'} and err
    assert not [o for o in bpy.data.objects if o.get(scene_build.PROP_KIND) == "model_hand"]
    assert call_op(bpy.ops.handshape.load_model, filepath=model_k3)[0] == {'FINISHED'}


def test_subdivision_levels(clean_scene):
    """The preview's subdivision level: the panel's setting, an operator's
    own, and a change that updates the loaded hand."""
    props = bpy.context.scene.handshape
    props.subdivision_levels = 2
    res, err = call_op(bpy.ops.handshape.load_template)
    assert res == {'FINISHED'}, err
    sub = [m for m in _hand().modifiers if m.type == 'SUBSURF'][0]
    assert sub.levels == 2 and sub.render_levels == 2
    props.subdivision_levels = 3
    assert sub.levels == 3 and sub.render_levels == 3
    res, err = call_op(bpy.ops.handshape.load_template, levels=1)
    assert res == {'FINISHED'}, err
    sub = [m for m in _hand().modifiers if m.type == 'SUBSURF'][0]
    assert sub.levels == 1 and sub.render_levels == 2
    res, err = call_op(bpy.ops.handshape.load_template, subdivision=False)
    assert res == {'FINISHED'}, err
    assert not [m for m in _hand().modifiers if m.type == 'SUBSURF']
    props.subdivision_levels = 4  # no preview modifier: nothing to update, no error
