"""bpy glue: turn binding objects (scans, models, fits) into Blender data.

No maths is re-implemented here beyond display helpers (colour maps, the
nearest-sample residual heatmap); everything else comes from the library.
"""

import math
import os

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import binding

# Custom property keys (documented in docs/blender.md)
PROP_SCAN = "handshape_scan"            # object: sidecar path of a point-cloud object
PROP_SUBJECT = "handshape_subject"      # object / collection: subject id
PROP_DATASET = "handshape_dataset"      # collection: dataset folder the subject came from
PROP_SUBJECT_DIR = "handshape_subject_dir"  # collection: folder of the subject's frames
PROP_MODEL = "handshape_model"          # object: model path ("" = template)
PROP_MODE_SCALE = "handshape_mode_scale"  # mesh object: beta per unit shape-key value, per mode
PROP_BETA = "handshape_beta"            # fitted hand object: the fit's beta
PROP_KIND = "handshape_kind"            # "scan", "camera", "model_hand", "model_rig", "fit_hand"

# OpenCV camera (x right, y down, z forward) -> Blender camera local frame
# (x right, y up, looking down -Z): a rotation of 180 degrees about X.
CV_TO_BLENDER_CAM = Matrix.Rotation(math.pi, 4, 'X')

SENSOR_WIDTH_MM = 36.0
FRAME_SPACING = 0.5   # metres between frames' cameras along X
SUBJECT_SPACING = 0.6  # metres between subjects along -Z


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------

def is_scan(obj):
    """A point-cloud object of an imported frame (fitted hands also record their
    scan's path, under the same key)."""
    return obj.get(PROP_KIND) == "scan" and bool(obj.get(PROP_SCAN))


def _link(obj, coll):
    coll.objects.link(obj)
    return obj


def ensure_collection(name, parent=None):
    parent = parent or bpy.context.scene.collection
    coll = bpy.data.collections.get(name)
    if coll is None or coll.library is not None:
        coll = bpy.data.collections.new(name)
    if coll.name not in parent.children:
        parent.children.link(coll)
    return coll


def colormap(t):
    """t in [0, 1] -> RGBA (n, 4) float32: blue -> cyan -> green -> yellow -> red."""
    t = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0)
    stops = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0],
                      [1.0, 0.0, 0.0]])
    x = t * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[:, None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    out = np.ones((len(t), 4), dtype=np.float32)
    out[:, :3] = rgb
    return out


def set_point_colors(mesh, name, rgba):
    attr = mesh.color_attributes.get(name)
    if attr is not None and (attr.domain != 'POINT' or attr.data_type != 'FLOAT_COLOR'):
        mesh.color_attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.color_attributes.new(name=name, type='FLOAT_COLOR', domain='POINT')
    attr.data.foreach_set("color", np.ascontiguousarray(rgba, dtype=np.float32).ravel())
    mesh.color_attributes.active_color = attr
    return attr


def set_point_float(mesh, name, values):
    attr = mesh.attributes.get(name)
    if attr is not None:
        mesh.attributes.remove(attr)
    attr = mesh.attributes.new(name=name, type='FLOAT', domain='POINT')
    attr.data.foreach_set("value", np.ascontiguousarray(values, dtype=np.float32))
    return attr


def point_mesh(name, points):
    mesh = bpy.data.meshes.new(name)
    n = len(points)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(points, dtype=np.float32).ravel())
    mesh.update()
    return mesh


def tri_mesh(name, vertices, faces):
    mesh = bpy.data.meshes.new(name)
    nv, nf = len(vertices), len(faces)
    mesh.vertices.add(nv)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(vertices, dtype=np.float32).ravel())
    mesh.loops.add(3 * nf)
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(faces, dtype=np.int32).ravel())
    mesh.polygons.add(nf)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * nf, 3, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(nf, 3, dtype=np.int32))
    mesh.polygons.foreach_set("use_smooth", np.ones(nf, dtype=bool))
    mesh.update(calc_edges=True)
    mesh.validate(verbose=False)
    return mesh


# --------------------------------------------------------------------------
# Scans
# --------------------------------------------------------------------------

def build_camera(name, info, coll):
    """A camera matching the frame's intrinsics (pinhole, OpenCV principal point)."""
    cam = bpy.data.cameras.new(name)
    cam.sensor_fit = 'HORIZONTAL'
    cam.sensor_width = SENSOR_WIDTH_MM
    cam.clip_start = 0.01
    cam.clip_end = 10.0
    if info.width > 0 and info.fx > 0:
        cam.lens = info.fx * SENSOR_WIDTH_MM / info.width
        # Blender shift is in units of the larger image dimension; +shift_y moves
        # the frame up. OpenCV's image y runs down.
        size = float(max(info.width, info.height))
        cam.shift_x = -(info.cx - (info.width - 1) / 2.0) / size
        cam.shift_y = (info.cy - (info.height - 1) / 2.0) / size
    obj = bpy.data.objects.new(name, cam)
    obj[PROP_KIND] = "camera"
    if info.width > 0:
        obj["handshape_resolution"] = [int(info.width), int(info.height)]
    _link(obj, coll)
    return obj


def parent_in_camera_frame(obj, cam_obj):
    """Parent obj to cam_obj so that obj's local coordinates are OpenCV camera
    coordinates of that camera."""
    obj.parent = cam_obj
    obj.matrix_parent_inverse = Matrix.Identity(4)
    obj.matrix_basis = CV_TO_BLENDER_CAM.copy()


def build_scan_object(scan, name, coll, cam_location):
    """One frame: a camera (placed at cam_location, looking along world +Y)
    and a vertex-only mesh of its points (camera coordinates) parented to it,
    coloured by depth. Returns (points_obj, camera_obj)."""
    info = scan.info()
    pts = scan.points()
    cam_obj = build_camera(name + ".camera", info, coll)
    cam_obj.location = cam_location
    cam_obj.rotation_euler = (math.pi / 2, 0.0, 0.0)  # look along +Y, up +Z
    mesh = point_mesh(name, pts)
    if len(pts):
        z = pts[:, 2]
        lo, hi = float(z.min()), float(z.max())
        t = (z - lo) / (hi - lo) if hi > lo else np.zeros_like(z)
        set_point_colors(mesh, "depth", colormap(t))
        set_point_float(mesh, "depth_m", z)
    obj = bpy.data.objects.new(name, mesh)
    obj[PROP_SCAN] = os.path.abspath(scan.path)
    obj[PROP_SUBJECT] = info.subject
    obj[PROP_KIND] = "scan"
    obj["handshape_num_points"] = len(pts)
    obj["handshape_is_left"] = bool(info.is_left)
    _link(obj, coll)
    parent_in_camera_frame(obj, cam_obj)
    return obj, cam_obj


def import_scans(paths, max_points=0, keep_all=False, dataset_folder=None, root_name="Handshape scans"):
    """Import sidecar paths: a collection per subject (under a root
    collection), a camera and a point object per frame. Returns (objects,
    errors) where errors lists (path, message) of frames that failed."""
    root = ensure_collection(root_name)
    by_subject = {}
    errors = []
    objs = []
    for path in paths:
        try:
            with binding.Scan.load(path, max_points=max_points, keep_all=keep_all) as scan:
                info = scan.info()
                subj = info.subject or os.path.basename(os.path.dirname(os.path.abspath(path)))
                if subj not in by_subject:
                    coll = bpy.data.collections.new(subj)
                    root.children.link(coll)
                    coll[PROP_SUBJECT] = subj
                    coll[PROP_SUBJECT_DIR] = os.path.dirname(os.path.abspath(path))
                    if dataset_folder:
                        coll[PROP_DATASET] = os.path.abspath(dataset_folder)
                    by_subject[subj] = [coll, 0, len(by_subject)]
                entry = by_subject[subj]
                coll, fi, si = entry
                name = "%s.%s" % (subj, os.path.splitext(os.path.basename(path))[0])
                loc = (fi * FRAME_SPACING, 0.0, -si * SUBJECT_SPACING)
                obj, _cam = build_scan_object(scan, name, coll, loc)
                entry[1] += 1
                objs.append(obj)
        except binding.HandshapeError as e:
            errors.append((path, str(e)))
    return objs, errors


def import_dataset(folder, max_points=0, keep_all=False):
    with binding.Dataset.open(folder) as ds:
        paths = [p for _name, frames in ds.subjects() for p in frames]
    root_name = "Handshape " + os.path.basename(os.path.normpath(folder))
    return import_scans(paths, max_points=max_points, keep_all=keep_all,
                        dataset_folder=folder, root_name=root_name)


# --------------------------------------------------------------------------
# Models
# --------------------------------------------------------------------------

def _bone_tails(joints, parents):
    """Tail of each joint's bone: the child joint (the wrist: its middle
    metacarpal child); tips continue their parent bone's direction at half its
    length."""
    names = binding.joint_names()
    children = {j: [c for c in range(len(parents)) if parents[c] == j] for j in range(len(parents))}
    tails = np.zeros_like(joints)
    for j in range(len(parents)):
        ch = children[j]
        if len(ch) == 1:
            tails[j] = joints[ch[0]]
        elif len(ch) > 1:
            pick = [c for c in ch if names[c] == "middle-finger-metacarpal"]
            tails[j] = joints[pick[0] if pick else ch[0]]
        else:
            p = parents[j]
            d = joints[j] - joints[p] if p >= 0 else np.array([0.0, 0.01, 0.0])
            n = np.linalg.norm(d)
            d = d / n if n > 0 else np.array([0.0, 1.0, 0.0])
            tails[j] = joints[j] + d * max(0.5 * n, 0.005)
        if np.linalg.norm(tails[j] - joints[j]) < 1e-5:
            tails[j] = joints[j] + np.array([0.0, 0.005, 0.0])
    return tails


def build_armature(name, joints, coll):
    """An armature object with the 25 WebXR-named bones at `joints` (25, 3)."""
    names = binding.joint_names()
    parents = binding.joint_parents()
    tails = _bone_tails(joints, parents)
    arm = bpy.data.armatures.new(name)
    arm.display_type = 'STICK'
    obj = bpy.data.objects.new(name, arm)
    _link(obj, coll)
    view_layer = bpy.context.view_layer
    prev_active = view_layer.objects.active
    prev_mode = bpy.context.object.mode if bpy.context.object else 'OBJECT'
    if prev_mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode='EDIT')
    try:
        ebs = []
        for j, nm in enumerate(names):
            eb = arm.edit_bones.new(nm)
            eb.head = Vector(joints[j])
            eb.tail = Vector(tails[j])
            eb.align_roll(Vector((0.0, 0.0, 1.0)))  # bone Z towards the back of the hand
            ebs.append(eb)
        for j, p in enumerate(parents):
            if p >= 0:
                ebs[j].parent = ebs[p]
                ebs[j].use_connect = False
    finally:
        bpy.ops.object.mode_set(mode='OBJECT')
        view_layer.objects.active = prev_active if prev_active else obj
    obj[PROP_KIND] = "model_rig"
    return obj


def mode_scales(model):
    """Beta per unit shape-key value for modes k = 2..K (1-based): 3 sigma_k,
    or 1 where sigma is unknown (as hs_export_model does)."""
    sigma = model.beta_sigma()
    return [3.0 * float(s) if s > 0 else 1.0 for s in sigma[1:]]


def build_model_hand(model, model_path="", name="Handshape hand", subdivision=True, coll=None, levels=1):
    """Mean hand (control mesh) + one shape key per mode k >= 2 + armature with
    vertex groups and an Armature modifier. Returns (mesh_obj, armature_obj)."""
    coll = coll or ensure_collection("Handshape model")
    faces = model.faces()
    mean_v, mean_j = model.basis(0)
    mesh = tri_mesh(name, mean_v, faces)
    obj = bpy.data.objects.new(name, mesh)
    _link(obj, coll)
    obj[PROP_MODEL] = model_path or ""
    obj[PROP_KIND] = "model_hand"
    K = model.num_components
    scales = mode_scales(model)
    obj[PROP_MODE_SCALE] = scales if scales else [0.0]
    obj["handshape_num_modes"] = K - 1
    if K > 1:
        obj.shape_key_add(name="Basis", from_mix=False)
        for k in range(1, K):
            vk, _ = model.basis(k)
            key = obj.shape_key_add(name="mode_%d" % (k + 1), from_mix=False)
            co = mean_v + scales[k - 1] * vk
            key.data.foreach_set("co", co.astype(np.float32).ravel())
            key.slider_min = -1.0
            key.slider_max = 1.0
            key.value = 0.0
    # skinning
    names = binding.joint_names()
    sj, sw = model.skinning()
    groups = [obj.vertex_groups.new(name=nm) for nm in names]
    for j, g in enumerate(groups):
        mask = (sj == j) & (sw > 0)
        verts = np.nonzero(mask.any(axis=1))[0]
        if len(verts) == 0:
            continue
        w = (sw * mask).sum(axis=1)[verts]
        # group by identical weights would be faster; per-vertex add is fine for ~1000 vertices
        for vi, wi in zip(verts.tolist(), w.tolist()):
            g.add([vi], wi, 'REPLACE')
    rig = build_armature(name + " rig", mean_j, coll)
    rig[PROP_MODEL] = model_path or ""
    obj.parent = rig
    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = rig
    if subdivision:
        add_subdivision(obj, levels=levels, render_levels=max(2, levels))
    return obj, rig


def add_subdivision(obj, levels=1, render_levels=2):
    """A Subdivision Surface modifier as a smooth preview of the control mesh.

    Blender's Catmull-Clark is not the model's Loop limit surface (the library's
    export computes that), so the preview keeps the subdivided points instead of
    pushing them to Catmull-Clark's limit: `use_limit_surface` off. With it on,
    the first evaluation of each mesh builds OpenSubdiv patch tables with every
    (triangle-generated) extraordinary vertex isolated: ~0.2-0.35 s per object
    for the 1035-vertex hand, against ~10 ms with it off (docs/blender.md)."""
    sub = obj.modifiers.new("Subdivision", 'SUBSURF')
    sub.levels = levels
    sub.render_levels = render_levels
    sub.use_limit_surface = False
    return sub


def mode_keys(obj):
    if obj is None or obj.type != 'MESH' or obj.data.shape_keys is None:
        return []
    return [kb for kb in obj.data.shape_keys.key_blocks if kb.name.startswith("mode_")]


def set_shape(obj, values):
    for kb, v in zip(mode_keys(obj), values):
        kb.value = float(v)


def beta_from_shape_keys(obj, K):
    """The beta that obj's shape-key values represent (beta_1 = 1)."""
    beta = np.zeros(K, dtype=np.float64)
    beta[0] = 1.0
    scales = list(obj.get(PROP_MODE_SCALE, []))
    for kb in mode_keys(obj):
        try:
            k = int(kb.name.split("_")[1]) - 1
        except (IndexError, ValueError):
            continue
        if 1 <= k < K and k - 1 < len(scales):
            beta[k] = kb.value * scales[k - 1]
    return beta


def animate_modes(obj, start=1, step=20):
    """Keyframe a sweep of each mode in turn: 0 -> -1 -> +1 -> 0 (i.e. -3 sigma
    to +3 sigma). Returns the last frame."""
    keys = mode_keys(obj)
    f = start
    for kb in keys:
        kb.value = 0.0
    for kb in keys:
        for dt, v in ((0, 0.0), (step // 2, -1.0), (step + step // 2, 1.0), (2 * step, 0.0)):
            kb.value = v
            kb.keyframe_insert("value", frame=f + dt)
        f += 2 * step
    for kb in keys:
        kb.value = 0.0
    return f


# --------------------------------------------------------------------------
# Shape-mode inspector
# --------------------------------------------------------------------------

INSPECTOR_COLLECTION = "Handshape inspector"
INSPECTOR_VALUES = (-1.0, 0.0, 1.0)  # shape-key values: -3 sigma, mean, +3 sigma


def _text_object(label, loc, coll, size=0.018):
    curve = bpy.data.curves.new("label " + label, 'FONT')
    curve.body = label
    curve.size = size
    curve.align_x = 'CENTER'
    obj = bpy.data.objects.new("label " + label, curve)
    obj.location = loc
    obj[PROP_KIND] = "inspector"
    coll.objects.link(obj)
    return obj


def clear_collection(coll):
    """Remove a collection's objects (and their mesh / curve / camera data once unused)."""
    stores = ((bpy.types.Mesh, bpy.data.meshes), (bpy.types.Curve, bpy.data.curves),
              (bpy.types.Camera, bpy.data.cameras))
    for obj in list(coll.objects):
        data = obj.data
        bpy.data.objects.remove(obj)
        if data is not None and data.users == 0:
            for typ, store in stores:
                if isinstance(data, typ):
                    store.remove(data)
                    break


def _world_bounds(objs):
    pts = np.array([(o.matrix_world @ Vector(b))[:] for o in objs for b in o.bound_box])
    return pts.min(0), pts.max(0)


def build_inspector(hand, gap=0.03, labels=True, camera=True):
    """The shape-mode inspector beside `hand`: a grid of copies, one row per mode
    (mode_2, mode_3, ...), columns at key values -1 / 0 / +1 (-3 sigma / mean /
    +3 sigma), in the collection "Handshape inspector" (rebuilt if it exists).

    Each copy has its own mesh (its own shape-key values), no armature and the
    hand's subdivision preview; cells are as large as the largest copy plus
    `gap` metres. With `camera`, an orthographic camera looks at the grid from
    +Z (the back of the hand) framing only the grid. Returns (copies in
    row-major order, camera object or None, (width, height) of the framed area
    in metres)."""
    keys = [k.name for k in mode_keys(hand)]
    coll = bpy.data.collections.get(INSPECTOR_COLLECTION)
    if coll is not None and coll.library is None:
        clear_collection(coll)
    coll = ensure_collection(INSPECTOR_COLLECTION)
    base = hand.matrix_world.to_translation()
    copies = []
    for kname in keys:
        for v in INSPECTOR_VALUES:
            dup = hand.copy()
            dup.data = hand.data.copy()
            dup.parent = None
            dup.animation_data_clear()
            if dup.data.shape_keys is not None:
                dup.data.shape_keys.animation_data_clear()
            for m in list(dup.modifiers):
                if m.type == 'ARMATURE':
                    dup.modifiers.remove(m)
            for kb in mode_keys(dup):
                kb.value = v if kb.name == kname else 0.0
            dup.matrix_world = Matrix.Translation(base)
            dup.name = "%s %+d sigma" % (kname, int(round(3 * v)))
            dup[PROP_KIND] = "inspector"
            coll.objects.link(dup)
            copies.append(dup)
    if not copies:
        return copies, None, (0.0, 0.0)
    # evaluate the copies once (shape keys + subdivision) for their sizes
    bpy.context.view_layer.update()
    boxes = [_world_bounds([o]) for o in copies]
    lo = np.min([b[0] for b in boxes], axis=0) - base
    hi = np.max([b[1] for b in boxes], axis=0) - base
    cell = (hi - lo)[:2] + gap
    label_w = 0.07 if labels else 0.0
    # grid to the right of the hand: the hand's own box, the row labels, a gap
    hand_lo, hand_hi = _world_bounds([hand]) if hand.bound_box else (base, base)
    x0 = max(float(hand_hi[0]), float(base.x + hi[0])) - float(base.x + lo[0]) + label_w + 3 * gap
    for i, dup in enumerate(copies):
        r, c = divmod(i, len(INSPECTOR_VALUES))
        dup.matrix_world = Matrix.Translation(
            (base.x + x0 + c * cell[0], base.y - r * cell[1], base.z))
    if labels:
        size = 0.15 * cell[0]
        for r, kname in enumerate(keys):
            t = _text_object(kname.replace("_", " "),
                             (base.x + x0 + lo[0] - gap / 2, base.y - r * cell[1] + (lo[1] + hi[1]) / 2,
                              base.z + hi[2]), coll, size=size)
            t.data.align_x = 'RIGHT'
        for c, lab in enumerate(("-3 sigma", "mean", "+3 sigma")):
            _text_object(lab, (base.x + x0 + c * cell[0] + (lo[0] + hi[0]) / 2,
                               base.y + hi[1] + gap / 2, base.z + hi[2]), coll, size=size)
    bpy.context.view_layer.update()
    glo, ghi = _world_bounds(list(coll.objects))
    size = (float(ghi[0] - glo[0]), float(ghi[1] - glo[1]))
    cam = None
    if camera:
        centre = (glo + ghi) / 2
        cam_data = bpy.data.cameras.new("inspector camera")
        cam_data.type = 'ORTHO'
        cam_data.ortho_scale = max(size) * 1.08
        cam = bpy.data.objects.new("inspector camera", cam_data)
        cam.location = (centre[0], centre[1], ghi[2] + 1.0)
        cam[PROP_KIND] = "inspector"
        coll.objects.link(cam)
    return copies, cam, size


# --------------------------------------------------------------------------
# Fitting
# --------------------------------------------------------------------------

def nearest_distances(points, targets, chunk=2048):
    """For each point, the distance to the nearest target (brute force, numpy)."""
    points = np.asarray(points, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    out = np.empty(len(points))
    tt = (targets ** 2).sum(1)
    for i in range(0, len(points), chunk):
        p = points[i:i + chunk]
        d2 = (p ** 2).sum(1)[:, None] - 2.0 * p @ targets.T + tt[None, :]
        out[i:i + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def build_fit(fit, model, scan_objs, model_path="", heat_max_mm=5.0, density=3):
    """A posed hand per fitted frame, parented to the scan's camera like its
    points, and a residual heatmap on each scan object. Returns the hand objects."""
    faces = model.faces()
    beta = fit.beta()
    hands = []
    coll_cache = {}
    for fi, sobj in enumerate(scan_objs):
        verts, mirrored = fit.posed_mesh(fi)
        fc = faces[:, ::-1].copy() if mirrored else faces
        name = sobj.name + ".fit"
        mesh = tri_mesh(name, verts, fc)
        hobj = bpy.data.objects.new(name, mesh)
        coll = sobj.users_collection[0] if sobj.users_collection else bpy.context.scene.collection
        _link(hobj, coll)
        hobj[PROP_KIND] = "fit_hand"
        hobj[PROP_BETA] = [float(b) for b in beta]
        hobj[PROP_MODEL] = model_path or ""
        hobj[PROP_SCAN] = sobj.get(PROP_SCAN, "")
        err = fit.frame_error(fi)
        hobj["handshape_residual_mm"] = [err["mean"] * 1e3, err["median"] * 1e3, err["p95"] * 1e3]
        # the points the fit used (their residual) and those it set aside
        use = fit.frame_use(fi)
        hobj["handshape_used_residual_mm"] = [use["mean"] * 1e3, use["median"] * 1e3, use["p95"] * 1e3]
        hobj["handshape_points_set_aside"] = [use["beyond_wrist"], use["far_side"]]
        # the keypoints the fit weighed down as a tracker's gross errors
        kw, _ = fit.keypoint_weights(fi)
        names = binding.joint_names()
        hobj["handshape_keypoints_distrusted"] = ", ".join(names[j] for j in range(len(kw)) if 0 < kw[j] < 0.5)
        # 1: the pose fit was stuck with the hand turned and another start was kept
        hobj["handshape_restarted"] = int(fit.restarted(fi))
        add_subdivision(hobj)
        if sobj.parent is not None:
            hobj.parent = sobj.parent
            hobj.matrix_parent_inverse = sobj.matrix_parent_inverse.copy()
            hobj.matrix_basis = sobj.matrix_basis.copy()
        else:
            hobj.matrix_world = sobj.matrix_world.copy()
        # residual heatmap: distance from each point to the nearest sample of the
        # posed limit surface (a dense sample; an approximation of the
        # point-to-surface distance, within ~the sample spacing).
        pts = np.array([v.co[:] for v in sobj.data.vertices], dtype=np.float64)
        if len(pts):
            try:
                samples, _n = model.limit_sample(verts.ravel(), density=density)
                if mirrored:
                    pass  # posed_mesh is already in camera coordinates (mirrored back)
            except binding.HandshapeError:
                samples = verts
            d = nearest_distances(pts, samples)
            set_point_float(sobj.data, "residual_mm", d * 1e3)
            set_point_colors(sobj.data, "residual", colormap(d * 1e3 / heat_max_mm))
            sobj["handshape_residual_max_mm"] = heat_max_mm
        hands.append(hobj)
    return hands
