import glob
import math
import os
import time

import bpy
import numpy as np
import pytest

from conftest import call_op
from handshape import binding, scene_build


def _scan_objs():
    return [o for o in bpy.data.objects if o.get(scene_build.PROP_SCAN)]


def test_import_dataset_folder(clean_scene, dataset):
    t0 = time.perf_counter()
    res, err = call_op(bpy.ops.handshape.import_dataset, directory=dataset)
    dt = time.perf_counter() - t0
    assert res == {'FINISHED'}, err
    objs = _scan_objs()
    assert len(objs) == 6
    print("\nimport: %.1f ms per 640x480 frame (1000 points)" % (1e3 * dt / len(objs)))
    subjects = sorted((c for c in bpy.data.collections if c.get(scene_build.PROP_SUBJECT_DIR)), key=lambda c: c.name)
    assert [c.name for c in subjects] == ["subject_000", "subject_001", "subject_002"]
    for c in subjects:
        assert c[scene_build.PROP_DATASET] == os.path.abspath(dataset)
        pts = [o for o in c.objects if o.get(scene_build.PROP_KIND) == "scan"]
        cams = [o for o in c.objects if o.type == 'CAMERA']
        assert len(pts) == 2 and len(cams) == 2
    for o in objs:
        with binding.Scan.load(o[scene_build.PROP_SCAN]) as s:
            assert len(o.data.vertices) == s.num_points > 100
            ref = s.points()
            info = s.info()
        assert len(o.data.polygons) == 0
        assert "depth" in o.data.color_attributes
        # points are parented to a matching camera, in its OpenCV frame
        cam = o.parent
        assert cam is not None and cam.type == 'CAMERA'
        assert math.isclose(cam.data.lens, info.fx * cam.data.sensor_width / info.width)
        local = np.array([v.co[:] for v in o.data.vertices])
        assert np.allclose(local, ref, atol=1e-6)
        # world: in front of the camera (its -Z), image-y down is world down
        cam_inv = cam.matrix_world.inverted()
        for i in (0, len(local) // 2):
            pc = cam_inv @ (o.matrix_world @ o.data.vertices[i].co)
            assert pc.z == pytest.approx(-ref[i, 2], abs=1e-5)
            assert pc.y == pytest.approx(-ref[i, 1], abs=1e-5)
            assert pc.x == pytest.approx(ref[i, 0], abs=1e-5)


def test_import_files_multiselect(clean_scene, dataset):
    files = sorted(glob.glob(os.path.join(dataset, "subject_001", "*.json")))
    res, err = call_op(bpy.ops.handshape.import_scans,
                       directory=os.path.dirname(files[0]),
                       files=[{"name": os.path.basename(f)} for f in files], max_points=300)
    assert res == {'FINISHED'}, err
    objs = _scan_objs()
    assert len(objs) == 2
    for o in objs:
        with binding.Scan.load(o[scene_build.PROP_SCAN], max_points=300) as s:
            assert len(o.data.vertices) == s.num_points <= 300


def test_camera_shift_from_principal_point(clean_scene, tmp_path):
    folder = str(tmp_path / "shift")
    binding.synth_dataset(folder, subjects=1, frames_per_subject=1, clean=True, width=320,
                          height=240, fx=240.0, fy=240.0, cx=150.0, cy=130.0)
    res, err = call_op(bpy.ops.handshape.import_dataset, directory=folder)
    assert res == {'FINISHED'}, err
    cam = [o for o in bpy.data.objects if o.type == 'CAMERA'][0]
    assert cam.data.shift_x == pytest.approx(-(150.0 - 159.5) / 320.0)
    assert cam.data.shift_y == pytest.approx((130.0 - 119.5) / 320.0)
    assert cam.data.lens == pytest.approx(240.0 * 36.0 / 320.0)


def test_import_bad_json_cancels(clean_scene, tmp_path):
    bad = tmp_path / "notascan.json"
    bad.write_text('{"hello": "world"}')
    res, err = call_op(bpy.ops.handshape.import_scans, filepath=str(bad))
    assert res == {'CANCELLED'}
    assert err and "format" in err.lower()
    garbage = tmp_path / "garbage.json"
    garbage.write_bytes(b"\x00\xff{{{")
    res, err = call_op(bpy.ops.handshape.import_scans, filepath=str(garbage))
    assert res == {'CANCELLED'} and err
    res, err = call_op(bpy.ops.handshape.import_dataset, directory=str(tmp_path / "missing"))
    assert res == {'CANCELLED'} and err
    assert not _scan_objs()
    # Blender is still alive and the add-on still works
    assert call_op(bpy.ops.handshape.load_template)[0] == {'FINISHED'}


def test_import_raw_640x480_timing(clean_scene, dataset):
    path = os.path.join(dataset, "subject_000", "frame_00.json")
    t0 = time.perf_counter()
    res, err = call_op(bpy.ops.handshape.import_scans, filepath=path, raw=True)
    dt = time.perf_counter() - t0
    assert res == {'FINISHED'}, err
    o = _scan_objs()[0]
    with binding.Scan.load(path, keep_all=True) as s:
        assert len(o.data.vertices) == s.num_points > 10000
    print("\nraw import: %.1f ms for %d points" % (dt * 1e3, len(o.data.vertices)))
