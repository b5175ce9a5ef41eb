import json
import os

import bpy
import numpy as np
import pytest

from conftest import call_op, reset_scene
from handshape import binding, operators, scene_build


def _import(dataset):
    res, err = call_op(bpy.ops.handshape.import_dataset, directory=dataset, max_points=300)
    assert res == {'FINISHED'}, err


def _fit_subject(dataset, model, subject, **fit_options):
    """Import the dataset, load the model, select one subject's scans and run the
    fit operator on them, as an artist would; returns those scans."""
    _import(dataset)
    res, err = call_op(bpy.ops.handshape.load_model, filepath=model)
    assert res == {'FINISHED'}, err
    scans = [o for o in bpy.data.collections[subject].objects
             if o.get(scene_build.PROP_KIND) == "scan"]
    for o in bpy.context.selected_objects:
        o.select_set(False)
    for o in scans:
        o.select_set(True)
    bpy.context.view_layer.objects.active = scans[0]
    res, err = call_op(bpy.ops.handshape.fit, **fit_options)
    assert res == {'FINISHED'}, err
    return scans


def test_learn_blocking_end_to_end(clean_scene, dataset, tmp_path):
    _import(dataset)
    assert bpy.app.background
    out = str(tmp_path / "learned.hsm")
    res, err = call_op(bpy.ops.handshape.learn, components=3, iterations=2, rounds=1,
                       max_points=150, robust_scale=0.01, filepath=out)
    assert res == {'FINISHED'}, err
    props = bpy.context.scene.handshape
    assert os.path.isfile(out) and props.model_path == out
    assert not props.learn_running and props.learn_status.startswith("Done")
    with binding.Model.load(out) as m:
        assert m.num_components == 3
        meta = m.metadata()
    hand = bpy.data.objects[props.hand_object]
    assert [k.name for k in scene_build.mode_keys(hand)] == ["mode_2", "mode_3"]


def test_learn_skin_weights_option(clean_scene, dataset, tmp_path):
    """'Learn skin weights' reaches the library: the saved model's weights moved
    off the template's and still sum to one per vertex."""
    _import(dataset)
    out = str(tmp_path / "learned_weights.hsm")
    res, err = call_op(bpy.ops.handshape.learn, components=3, iterations=2, rounds=1,
                       max_points=150, learn_weights=True, build_hand=False, filepath=out)
    assert res == {'FINISHED'}, err
    with binding.Model.load(out) as m, binding.Model.template() as t:
        joints, w = m.skinning()
        tjoints, tw = t.skinning()
    assert np.array_equal(joints, tjoints)  # the template's joint slots
    assert np.all(w >= 0) and np.allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert np.abs(w - tw).max() > 1e-4


def test_learning_state_not_restored_from_file(clean_scene, tmp_path):
    """A .blend saved while learning ran: after loading it no job runs, so the panels
    are back to their normal layout and Learn is available again."""
    props = bpy.context.scene.handshape
    props.learn_running = True
    path = str(tmp_path / "saved_while_learning.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    props = bpy.context.scene.handshape
    assert not props.learn_running and not props.learn_cancel
    assert props.learn_status.startswith("Interrupted")


def test_panels_minimal_while_learning(clean_scene):
    """While learning runs only the main and Learn panels show (the sidebar redraw per
    progress report stays cheap); afterwards all of them again."""
    from handshape import panels
    props = bpy.context.scene.handshape
    hidden = (panels.HANDSHAPE_PT_scans, panels.HANDSHAPE_PT_model, panels.HANDSHAPE_PT_fit,
              panels.HANDSHAPE_PT_export)
    assert all(c.poll(bpy.context) for c in hidden)
    props.learn_running = True
    try:
        assert not any(c.poll(bpy.context) for c in hidden)
    finally:
        props.learn_running = False
    assert all(c.poll(bpy.context) for c in hidden)


def test_learn_subset_of_collections(clean_scene, dataset, tmp_path):
    _import(dataset)
    bpy.data.collections["subject_002"].handshape_learn = False
    colls = operators.learn_collections(bpy.context)
    folder, tmp = operators.make_learn_dataset(colls)
    try:
        assert tmp is not None
        with binding.Dataset.open(folder) as ds:
            assert [n for n, _f in ds.subjects()] == ["subject_000", "subject_001"]
    finally:
        import shutil
        shutil.rmtree(tmp)
    bpy.data.collections["subject_001"].handshape_learn = False
    assert not bpy.ops.handshape.learn.poll()  # fewer than 2 subjects


def test_learn_bad_option_reports_error(clean_scene, dataset, tmp_path):
    _import(dataset)
    res, err = call_op(bpy.ops.handshape.learn, components=3, iterations=1, rounds=1,
                       max_points=150, filepath=str(tmp_path / "no" / "such" / "dir.hsm"))
    assert res == {'CANCELLED'} and err
    assert not bpy.context.scene.handshape.learn_running


def test_fit_and_export(clean_scene, dataset, model_k3, tmp_path):
    scans = _fit_subject(dataset, model_k3, "subject_001", iterations=5, max_points=300)
    hands = [o for o in bpy.data.objects if o.get(scene_build.PROP_KIND) == "fit_hand"]
    assert len(hands) == 2
    props = bpy.context.scene.handshape
    beta = json.loads(props.last_fit_beta)
    assert len(beta) == 3 and beta[0] == 1.0
    with binding.Model.load(model_k3) as m:
        nv = m.num_vertices
    for s, h in zip(scans, hands):
        assert len(h.data.vertices) == nv
        assert h.parent == s.parent  # same camera frame as the points
        attr = s.data.attributes["residual_mm"]
        assert "residual" in s.data.color_attributes
        d = np.zeros(len(s.data.vertices), dtype=np.float32)
        attr.data.foreach_get("value", d)
        # the posed hand lies on its points: nearest-sample residual of a few mm
        assert np.median(d) < 5.0, np.median(d)
        # world-space check: hand and points overlap
        hw = np.array([(h.matrix_world @ v.co)[:] for v in h.data.vertices])
        sw = np.array([(s.matrix_world @ v.co)[:] for v in s.data.vertices])
        assert np.linalg.norm(hw.mean(0) - sw.mean(0)) < 0.05
        # the residual of the points the fit used, and the count of those it
        # set aside (beyond the wrist, on the far side), next to all points'
        used, aside = h["handshape_used_residual_mm"], h["handshape_points_set_aside"]
        assert len(used) == 3 and len(aside) == 2 and min(aside) >= 0, (list(used), list(aside))
        assert 0 < used[0] <= h["handshape_residual_mm"][0], (list(used), list(h["handshape_residual_mm"]))
    with binding.Model.load(model_k3) as m, binding.Fit.run(m, [s[scene_build.PROP_SCAN] for s in scans],
                                                         max_points=300, iterations=5) as fit:
        for f in range(fit.num_frames):
            use, err = fit.frame_use(f), fit.frame_error(f)
            assert use["num_used"] + use["beyond_wrist"] + use["far_side"] == err["num_points"], (use, err)
            assert use["num_used"] > err["num_points"] // 2 and use["mean"] <= err["mean"], (use, err)
        aside = sum(fit.frame_use(f)["beyond_wrist"] + fit.frame_use(f)["far_side"] for f in range(fit.num_frames))
    assert ("set aside" in props.last_fit_summary) == (aside > 0), (aside, props.last_fit_summary)
    print("\nfit: " + props.last_fit_summary)
    # fitted hands record their scan's path too, but are not scans: selected along
    # with the scans, they are neither fitted nor counted as scans
    for o in hands + scans:
        o.select_set(True)
    assert sorted(o.name for o in operators._scan_objects(bpy.context)) == sorted(
        o.name for o in scans)
    assert not scene_build.is_scan(hands[0]) and scene_build.is_scan(scans[0])
    for h in hands:
        h.select_set(False)

    # export the personalized hand through hs_export_hand
    glb = str(tmp_path / "hand.glb")
    res, err = call_op(bpy.ops.handshape.export_hand, filepath=glb, source='FIT')
    assert res == {'FINISHED'}, err
    assert os.path.getsize(glb) > 1000
    with open(glb, "rb") as f:
        assert f.read(4) == b"glTF"

    # it imports back as a 25-bone rig
    reset_scene()
    # Blender 3.4's glTF importer uses np.bool (removed in numpy 1.24); vars(),
    # not hasattr(), because numpy's module __getattr__ warns about the alias
    if "bool" not in vars(np):
        np.bool = bool
    assert bpy.ops.import_scene.gltf(filepath=glb) == {'FINISHED'}
    arms = [o for o in bpy.data.objects if o.type == 'ARMATURE']
    assert len(arms) == 1 and len(arms[0].data.bones) == 25
    assert "index-finger-tip" in arms[0].data.bones
    meshes = [o for o in bpy.data.objects if o.type == 'MESH']
    assert meshes and any(m.type == 'ARMATURE' for m in meshes[0].modifiers)


def test_export_from_shape_keys(clean_scene, model_k3, tmp_path):
    assert call_op(bpy.ops.handshape.load_model, filepath=model_k3)[0] == {'FINISHED'}
    hand = bpy.data.objects[bpy.context.scene.handshape.hand_object]
    scene_build.mode_keys(hand)[0].value = 0.7
    glb = str(tmp_path / "keys.glb")
    res, err = call_op(bpy.ops.handshape.export_hand, filepath=glb, source='SHAPE_KEYS',
                       morph_targets=True)
    assert res == {'FINISHED'}, err
    assert os.path.getsize(glb) > 1000
    # no fit yet: FIT source is an error, not a crash
    res, err = call_op(bpy.ops.handshape.export_hand, filepath=str(tmp_path / "x.glb"),
                       source='FIT')
    assert res == {'CANCELLED'} and "no fit" in err
    res, err = call_op(bpy.ops.handshape.export_hand,
                       filepath=str(tmp_path / "missing" / "x.glb"))
    assert res == {'CANCELLED'} and err


def test_fit_bad_scan_cancels(clean_scene, dataset, tmp_path):
    _import(dataset)
    s = [o for o in bpy.data.objects if o.get(scene_build.PROP_KIND) == "scan"][0]
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2, 3]")
    s[scene_build.PROP_SCAN] = str(bad)
    for o in bpy.context.selected_objects:
        o.select_set(False)
    s.select_set(True)
    res, err = call_op(bpy.ops.handshape.fit, iterations=2)
    assert res == {'CANCELLED'} and err
    assert not [o for o in bpy.data.objects if o.get(scene_build.PROP_KIND) == "fit_hand"]


def test_fit_reweighs_noisy_keypoints(clean_scene, model_k3, tmp_path):
    """A tracker noisier than the tuned 10 mm: the library measures its keypoints
    against the fitted joints and weighs them less (binding), and the fit
    operator's summary, shown in the panel, says so; default keypoints do not."""
    noisy = str(tmp_path / "noisy")
    binding.synth_dataset(noisy, subjects=1, frames_per_subject=2, seed=7, keypoint_noise=0.04)
    frames = [os.path.join(noisy, "subject_000", "frame_%02d.json" % f) for f in range(2)]
    with binding.Model.load(model_k3) as m, binding.Fit.run(m, frames, max_points=300) as fit:
        kp = fit.keypoint_error()
    assert kp["count"] == 50, kp
    assert kp["rms"] > 0.04 and 0.125 <= kp["weight_factor"] < 0.75, kp
    _fit_subject(noisy, model_k3, "subject_000", max_points=300)
    summary = bpy.context.scene.handshape.last_fit_summary
    assert "keypoints" in summary and "weighed x0." in summary, summary
    print("\nfit: " + summary)


def _turned(theta, axis, degrees):
    """theta with its global rotation R turned to R Rot(axis, degrees)."""
    def rot(w):
        a = float(np.linalg.norm(w))
        if a < 1e-12:
            return np.eye(3)
        k = np.asarray(w) / a
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)
    w = np.zeros(3)
    w[axis] = np.radians(degrees)
    R = rot(theta[3:6]) @ rot(w)
    a = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(a)) * a
    out = list(theta)
    out[3:6] = [float(x) for x in v]
    return out


def test_fit_restarts_stuck_frame(clean_scene, model_k3, tmp_path):
    """A frame whose start has the hand turned (its sidecar's init pose: the
    true pose turned -45 degrees about the hand's x axis) leaves the pose fit
    stuck with the scan unexplained; the fit refits it from other starts, the
    binding says which frame, the operator's summary counts it and the hand
    carries handshape_restarted. (Until session 22 the start was turned -30
    degrees about z; since the fits weigh out points on the surface's far
    side, the pose stage recovers from that, and from -60 about z, by
    itself.)"""
    data = str(tmp_path / "turned")
    binding.synth_dataset(data, subjects=1, frames_per_subject=2, seed=7)
    path = os.path.join(data, "subject_000", "frame_00.json")
    with open(path) as fh:
        side = json.load(fh)
    side["init"] = {"pose": {"theta": _turned(side["ground_truth"]["pose"]["theta"], 0, -45)}}
    with open(path, "w") as fh:
        json.dump(side, fh)
    frames = [path, os.path.join(data, "subject_000", "frame_01.json")]
    with binding.Model.load(model_k3) as m, binding.Fit.run(m, frames, max_points=300) as fit:
        flags = [fit.restarted(f) for f in range(2)]
        errs = [fit.frame_error(f)["median"] * 1e3 for f in range(2)]
    assert flags == [True, False], (flags, errs)
    assert errs[0] < 1.5 * errs[1], errs
    _fit_subject(data, model_k3, "subject_000", max_points=300)
    summary = bpy.context.scene.handshape.last_fit_summary
    assert "1 frame refitted from another start" in summary, summary
    hands = sorted((o for o in bpy.data.collections["subject_000"].objects
                    if o.get(scene_build.PROP_KIND) == "fit_hand"), key=lambda o: o.name)
    assert [h["handshape_restarted"] for h in hands] == [1, 0], [(h.name, h["handshape_restarted"]) for h in hands]
    print("\nfit: %s (scan medians %.2f / %.2f mm)" % (summary, errs[0], errs[1]))


def test_fit_distrusts_lost_keypoints(clean_scene, model_k3, tmp_path):
    """A tracker that loses fingers (synthetic gross keypoint errors): the
    keypoints the fit weighs down (binding) are ones the generator moved, and
    the fit operator's summary counts them."""
    lost = str(tmp_path / "lost")
    binding.synth_dataset(lost, subjects=1, frames_per_subject=2, seed=7, keypoint_outlier_percent=30)
    frames = [os.path.join(lost, "subject_000", "frame_%02d.json" % f) for f in range(2)]
    names = list(binding.joint_names())
    moved_w, kept_w, distrusted, wrong = [], [], 0, 0
    with binding.Model.load(model_k3) as m, binding.Fit.run(m, frames, max_points=300) as fit:
        for f, path in enumerate(frames):
            with open(path) as fh:
                moved = set(json.load(fh)["ground_truth"]["keypoint_outliers"])
            w, n = fit.keypoint_weights(f)
            assert w.shape == (25,) and ((w > 0) & (w <= 1)).all(), w
            assert n == int((w < 0.5).sum())
            distrusted += n
            moved_w += [w[j] for j in range(25) if names[j] in moved]
            kept_w += [w[j] for j in range(25) if names[j] not in moved]
            wrong += sum(1 for j in range(25) if w[j] < 0.5 and names[j] not in moved)
    assert wrong <= 1, "%d of %d distrusted keypoints were not moved" % (wrong, distrusted)
    assert moved_w and sum(moved_w) / len(moved_w) < 0.9, moved_w
    assert sum(kept_w) / len(kept_w) > 0.98, kept_w
    # the same fit through the operator, pinned to the binding's settings
    # (the operator defaults to 3000 points): the same keypoints distrusted
    scans = _fit_subject(lost, model_k3, "subject_000", max_points=300, iterations=1)
    summary = bpy.context.scene.handshape.last_fit_summary
    if distrusted:
        assert "distrusted" in summary, summary
    # each fitted hand names its frame's distrusted keypoints (custom property)
    hands = [o for o in bpy.data.collections["subject_000"].objects
             if o.get(scene_build.PROP_KIND) == "fit_hand"]
    assert len(hands) == len(scans), hands
    listed = [n for h in hands for n in h["handshape_keypoints_distrusted"].split(", ") if n]
    assert len(listed) == distrusted and all(n in names for n in listed), listed
    print("\nfit: %s (moved keypoints' mean weight %.2f)" % (summary, sum(moved_w) / len(moved_w)))
