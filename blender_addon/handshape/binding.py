"""The one ctypes binding of libhandshape (core/include/handshape.h).

Free of bpy: importable from any Python with numpy. Every C function the
add-on uses is declared here with its argtypes/restype; every array is
checked (dtype float64/int32, C-contiguous, size) before it reaches C; every
non-OK status becomes a HandshapeError(status, message) carrying
hs_last_error() of the calling thread.

Threading: a ctypes call releases the GIL, so long calls (learn, fit, synth)
may run on a worker thread. The error message is thread-local in the
library, and this module reads it on the thread that made the call.
"""

import ctypes
import os
import sys
import threading

import numpy as np

# HS_VERSION of the header this binding was written against (0.1.0).
HS_VERSION = 100
HS_NUM_JOINTS = 25
HS_MAX_INFLUENCES = 4

HS_OK = 0
STATUS_NAMES = {
    0: "ok", 1: "invalid argument", 2: "out of range", 3: "buffer too small",
    4: "no memory", 5: "i/o error", 6: "format error", 7: "unsupported",
    8: "numeric", 9: "cancelled", 10: "internal",
}
HS_ERR_CANCELLED = 9

LIB_NAME = "libhandshape.so" if sys.platform.startswith("linux") else (
    "libhandshape.dylib" if sys.platform == "darwin" else "handshape.dll")


class HandshapeError(Exception):
    """A library call returned a non-OK hs_status."""

    def __init__(self, status, message):
        self.status = int(status)
        self.message = message
        super().__init__(status, message)

    def __str__(self):
        name = STATUS_NAMES.get(self.status, "status %d" % self.status)
        return "%s: %s" % (name, self.message) if self.message else name

    @property
    def cancelled(self):
        return self.status == HS_ERR_CANCELLED


class LibraryNotFound(HandshapeError):
    def __init__(self, message):
        super().__init__(-1, message)

    def __str__(self):
        return self.message


# --------------------------------------------------------------------------
# Structures (mirror the header exactly; ctypes applies C alignment)
# --------------------------------------------------------------------------

class hs_progress(ctypes.Structure):
    _fields_ = [("stage", ctypes.c_char_p), ("stage_index", ctypes.c_int),
                ("num_stages", ctypes.c_int), ("step", ctypes.c_int), ("total", ctypes.c_int),
                ("cost", ctypes.c_double), ("elapsed", ctypes.c_double),
                ("what", ctypes.c_char_p)]


class hs_scan_options(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("max_points", ctypes.c_int),
                ("depth_min", ctypes.c_double), ("depth_max", ctypes.c_double),
                ("band", ctypes.c_double), ("radius", ctypes.c_double),
                ("keep_all", ctypes.c_int)]


class hs_scan_info(ctypes.Structure):
    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int),
                ("fx", ctypes.c_double), ("fy", ctypes.c_double),
                ("cx", ctypes.c_double), ("cy", ctypes.c_double),
                ("depth_scale", ctypes.c_double), ("is_left", ctypes.c_int),
                ("from_points", ctypes.c_int), ("subject", ctypes.c_char * 64),
                ("has_keypoints", ctypes.c_int), ("num_keypoints", ctypes.c_int),
                ("has_pose", ctypes.c_int), ("has_ground_truth", ctypes.c_int),
                ("has_mask", ctypes.c_int), ("num_pose_values", ctypes.c_size_t),
                ("num_raw_points", ctypes.c_size_t), ("num_points", ctypes.c_size_t)]


class hs_learn_options(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("components", ctypes.c_int),
                ("method", ctypes.c_int), ("max_points", ctypes.c_int),
                ("iterations", ctypes.c_int), ("rounds", ctypes.c_int),
                ("robust_scale", ctypes.c_double), ("learn_weights", ctypes.c_int),
                ("smoothness", ctypes.c_double), ("threads", ctypes.c_int)]


class hs_fit_options(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("max_points", ctypes.c_int),
                ("iterations", ctypes.c_int), ("threads", ctypes.c_int)]


class hs_export_options(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("level", ctypes.c_int),
                ("animation", ctypes.c_int), ("morph_targets", ctypes.c_int),
                ("format", ctypes.c_int)]


class hs_synth_options(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("seed", ctypes.c_uint64),
                ("subjects", ctypes.c_int), ("frames_per_subject", ctypes.c_int),
                ("width", ctypes.c_int), ("height", ctypes.c_int),
                ("fx", ctypes.c_double), ("fy", ctypes.c_double),
                ("cx", ctypes.c_double), ("cy", ctypes.c_double),
                ("depth_noise", ctypes.c_double), ("keypoint_noise", ctypes.c_double),
                ("clean", ctypes.c_int), ("full_visibility", ctypes.c_int),
                ("full_points", ctypes.c_int), ("left_fraction_percent", ctypes.c_int),
                ("first_subject", ctypes.c_int), ("no_forearm", ctypes.c_int),
                ("no_wall", ctypes.c_int), ("keypoint_outlier_percent", ctypes.c_int),
                ("skin_smoothing", ctypes.c_int), ("view_spread_deg", ctypes.c_double),
                ("factored_shapes", ctypes.c_int), ("shape_detail", ctypes.c_double)]


def _options(cls, **kw):
    o = cls()
    ctypes.memset(ctypes.byref(o), 0, ctypes.sizeof(o))
    o.size = ctypes.sizeof(cls)
    for k, v in kw.items():
        if not hasattr(o, k):
            raise TypeError("%s has no field %r" % (cls.__name__, k))
        setattr(o, k, v)
    return o


PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(hs_progress))

# --------------------------------------------------------------------------
# Library loading and declarations
# --------------------------------------------------------------------------

_P = ctypes.c_void_p
_D = ctypes.POINTER(ctypes.c_double)
_I32 = ctypes.POINTER(ctypes.c_int32)
_SZ = ctypes.c_size_t
_S = ctypes.c_int  # hs_status (enum: int)
_STR = ctypes.c_char_p

_SIGNATURES = {
    "hs_version": (ctypes.c_int, []),
    "hs_version_string": (_STR, []),
    "hs_status_str": (_STR, [ctypes.c_int]),
    "hs_last_error": (_STR, []),
    # model
    "hs_model_create_template": (_S, [ctypes.POINTER(_P)]),
    "hs_model_destroy": (None, [_P]),
    "hs_model_num_vertices": (ctypes.c_int, [_P]),
    "hs_model_num_faces": (ctypes.c_int, [_P]),
    "hs_model_num_joints": (ctypes.c_int, [_P]),
    "hs_model_num_components": (ctypes.c_int, [_P]),
    "hs_model_num_pose_dofs": (ctypes.c_int, [_P]),
    "hs_model_get_faces": (_S, [_P, _I32, _SZ]),
    "hs_model_get_basis": (_S, [_P, ctypes.c_int, _D, _SZ, _D, _SZ]),
    "hs_model_get_skinning": (_S, [_P, _I32, _SZ, _D, _SZ]),
    "hs_joint_name": (_STR, [ctypes.c_int]),
    "hs_joint_parent": (ctypes.c_int, [ctypes.c_int]),
    "hs_joint_index": (ctypes.c_int, [_STR]),
    "hs_model_get_pose_dof": (_S, [_P, ctypes.c_int, ctypes.POINTER(_STR),
                                   ctypes.POINTER(ctypes.c_int), _D, _D]),
    "hs_model_pose": (_S, [_P, _D, _SZ, _D, _SZ, _D, _SZ, _D, _SZ]),
    "hs_mesh_write": (_S, [_STR, _D, _SZ, _I32, _SZ]),
    "hs_model_save": (_S, [_P, _STR]),
    "hs_model_load": (_S, [_STR, ctypes.POINTER(_P)]),
    "hs_model_get_beta_sigma": (_S, [_P, _D, _SZ]),
    "hs_model_metadata": (_STR, [_P]),
    "hs_model_create_from_basis": (_S, [_P, ctypes.c_int, _D, _SZ, _D, _SZ, _D, _SZ, _STR,
                                        ctypes.POINTER(_P)]),
    # export
    "hs_export_hand": (_S, [_P, _D, _SZ, ctypes.POINTER(hs_export_options), _STR]),
    "hs_export_model": (_S, [_P, ctypes.POINTER(hs_export_options), _STR]),
    # surface
    "hs_surface_create": (_S, [_P, ctypes.POINTER(_P)]),
    "hs_surface_destroy": (None, [_P]),
    "hs_surface_sample": (_S, [_P, _D, _SZ, ctypes.c_int, _SZ, _I32, _D, _D, _D,
                               ctypes.POINTER(_SZ)]),
    # synth
    "hs_synth_dataset": (_S, [_STR, ctypes.POINTER(hs_synth_options), PROGRESS_FN, _P]),
    # scans
    "hs_scan_load": (_S, [_STR, ctypes.POINTER(hs_scan_options), ctypes.POINTER(_P)]),
    "hs_scan_destroy": (None, [_P]),
    "hs_scan_num_points": (_SZ, [_P]),
    "hs_scan_get_points": (_S, [_P, _D, _SZ, _D, _SZ]),
    "hs_scan_get_info": (_S, [_P, ctypes.POINTER(hs_scan_info)]),
    "hs_scan_get_keypoints": (_S, [_P, _D, _SZ, _I32, _SZ]),
    # datasets
    "hs_dataset_open": (_S, [_STR, ctypes.POINTER(_P)]),
    "hs_dataset_destroy": (None, [_P]),
    "hs_dataset_num_subjects": (ctypes.c_int, [_P]),
    "hs_dataset_num_frames": (ctypes.c_int, [_P, ctypes.c_int]),
    "hs_dataset_subject_name": (_STR, [_P, ctypes.c_int]),
    "hs_dataset_frame_path": (_STR, [_P, ctypes.c_int, ctypes.c_int]),
    # learn / fit
    "hs_learn": (_S, [_P, ctypes.POINTER(hs_learn_options), PROGRESS_FN, _P,
                      ctypes.POINTER(_P)]),
    "hs_fit_frames": (_S, [_P, ctypes.POINTER(_STR), _SZ, ctypes.POINTER(hs_fit_options),
                           PROGRESS_FN, _P, ctypes.POINTER(_P)]),
    "hs_fit_destroy": (None, [_P]),
    "hs_fit_num_frames": (ctypes.c_int, [_P]),
    "hs_fit_get_beta": (_S, [_P, _D, _SZ]),
    "hs_fit_get_pose": (_S, [_P, ctypes.c_int, _D, _SZ]),
    "hs_fit_get_frame_error": (_S, [_P, ctypes.c_int, _D, _D, _D, ctypes.POINTER(_SZ)]),
    "hs_fit_get_frame_use": (_S, [_P, ctypes.c_int, ctypes.POINTER(_SZ), ctypes.POINTER(_SZ),
                                  ctypes.POINTER(_SZ), _D, _D, _D]),
    "hs_fit_get_keypoint_error": (_S, [_P, _D, ctypes.POINTER(ctypes.c_int), _D]),
    "hs_fit_get_keypoint_weights": (_S, [_P, ctypes.c_int, _D, _SZ, ctypes.POINTER(ctypes.c_int)]),
    "hs_fit_get_frame_restarted": (_S, [_P, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]),
    "hs_fit_get_posed_mesh": (_S, [_P, ctypes.c_int, _D, _SZ, ctypes.POINTER(ctypes.c_int)]),
    "hs_fit_write_report": (_S, [_P, _P, _STR]),
}

_lib = None
_lib_path = None
_lock = threading.Lock()


def default_library_path():
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), LIB_NAME)


def load_library(path=None):
    """Load libhandshape (from `path`, else next to this file), declare every
    signature and check hs_version() == HS_VERSION. Returns the CDLL.
    Raises LibraryNotFound with a message saying what to do."""
    global _lib, _lib_path
    with _lock:
        want = os.path.abspath(path) if path else default_library_path()
        if _lib is not None and _lib_path == want:
            return _lib
        if not os.path.isfile(want):
            raise LibraryNotFound(
                "libhandshape not found at %s: install the add-on zip built by "
                "tools/build_addon.sh (it contains the library), or set the library path "
                "in the add-on preferences" % want)
        try:
            lib = ctypes.CDLL(want)
        except OSError as e:
            raise LibraryNotFound("cannot load %s: %s" % (want, e))
        missing = []
        for name, (restype, argtypes) in _SIGNATURES.items():
            try:
                fn = getattr(lib, name)
            except AttributeError:
                missing.append(name)
                continue
            fn.restype = restype
            fn.argtypes = argtypes
        if missing:
            raise LibraryNotFound("%s lacks functions %s: it was built from other sources"
                                  % (want, ", ".join(missing)))
        v = lib.hs_version()
        if v != HS_VERSION:
            raise LibraryNotFound(
                "%s is version %s (%d) but this add-on needs %d (0.1.0): rebuild the add-on "
                "zip with tools/build_addon.sh" % (want, lib.hs_version_string().decode(), v,
                                                  HS_VERSION))
        _lib, _lib_path = lib, want
        return lib


def lib():
    if _lib is None:
        load_library()
    return _lib


def library_path():
    return _lib_path


def version_string():
    return lib().hs_version_string().decode()


def _check(status):
    if status != HS_OK:
        msg = _lib.hs_last_error()
        raise HandshapeError(status, msg.decode("utf-8", "replace") if msg else "")


def _enc(path):
    if not isinstance(path, (str, bytes, os.PathLike)):
        raise TypeError("path must be a str, not %s" % type(path).__name__)
    return os.fsencode(path)


# --------------------------------------------------------------------------
# Array checks
# --------------------------------------------------------------------------

def _arr(a, dtype, size=None, name="array"):
    """Check a numpy array for C: exact dtype, C-contiguous, size; returns
    (array, pointer, count). No silent conversion: a wrong array is the
    caller's bug and is raised as TypeError/ValueError."""
    if not isinstance(a, np.ndarray):
        raise TypeError("%s must be a numpy array, not %s" % (name, type(a).__name__))
    if a.dtype != np.dtype(dtype):
        raise TypeError("%s must have dtype %s, not %s" % (name, np.dtype(dtype), a.dtype))
    if not a.flags["C_CONTIGUOUS"]:
        raise ValueError("%s must be C-contiguous" % name)
    if size is not None and a.size != size:
        raise ValueError("%s must have %d elements, not %d" % (name, size, a.size))
    ctype = ctypes.c_double if np.dtype(dtype) == np.float64 else ctypes.c_int32
    return a.ctypes.data_as(ctypes.POINTER(ctype)), a.size


def as_f64(a, name="array"):
    """Convenience for callers: a C-contiguous float64 copy/view of a."""
    return np.ascontiguousarray(a, dtype=np.float64)


# --------------------------------------------------------------------------
# Progress adapter
# --------------------------------------------------------------------------

class Progress:
    """Adapter from a Python callable to hs_progress_fn.

    `callback(info: dict) -> bool` (True cancels) may be None. The adapter
    keeps its CFUNCTYPE object referenced for as long as it lives (keep the
    adapter alive during the call: the wrappers below do). `cancel()` may be
    called from any thread: the next progress report returns non-zero. The
    latest report is in `.last` (a dict) for a UI thread to poll.
    Exceptions in the callback are stored in `.error` and cancel the call."""

    def __init__(self, callback=None):
        self.callback = callback
        self.cancel_requested = False
        self.last = None
        self.error = None
        self.calls = 0
        self._cfn = PROGRESS_FN(self._trampoline)

    def cancel(self):
        self.cancel_requested = True

    def _trampoline(self, user, p):
        try:
            pr = p.contents
            info = {
                "stage": pr.stage.decode("utf-8", "replace") if pr.stage else "",
                "stage_index": pr.stage_index, "num_stages": pr.num_stages,
                "step": pr.step, "total": pr.total, "cost": pr.cost,
                "elapsed": pr.elapsed,
                "what": pr.what.decode("utf-8", "replace") if pr.what else "",
            }
            self.last = info
            self.calls += 1
            if self.callback is not None and self.callback(info):
                self.cancel_requested = True
        except BaseException as e:  # never let an exception cross into C
            self.error = e
            self.cancel_requested = True
        return 1 if self.cancel_requested else 0

    @property
    def cfn(self):
        return self._cfn


def _progress_arg(progress):
    if progress is None:
        return None, PROGRESS_FN()  # NULL function pointer
    if not isinstance(progress, Progress):
        progress = Progress(progress)
    return progress, progress.cfn


def _check_progress(status, adapter):
    if adapter is not None and adapter.error is not None and status == HS_ERR_CANCELLED:
        raise adapter.error
    _check(status)


# --------------------------------------------------------------------------
# Handles
# --------------------------------------------------------------------------

class _Handle:
    _destroy = None

    def __init__(self, ptr):
        self._h = ptr  # c_void_p
        self._lib = lib()

    @property
    def handle(self):
        if self._h is None or not self._h.value:
            raise ValueError("%s is closed" % type(self).__name__)
        return self._h

    def close(self):
        h, self._h = getattr(self, "_h", None), None
        if h is not None and h.value:
            getattr(self._lib, self._destroy)(h)

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def closed(self):
        return self._h is None


def joint_names():
    L = lib()
    return [L.hs_joint_name(j).decode() for j in range(HS_NUM_JOINTS)]


def joint_parents():
    L = lib()
    return [L.hs_joint_parent(j) for j in range(HS_NUM_JOINTS)]


class Model(_Handle):
    _destroy = "hs_model_destroy"

    @classmethod
    def template(cls):
        out = _P()
        _check(lib().hs_model_create_template(ctypes.byref(out)))
        return cls(out)

    @classmethod
    def load(cls, path):
        out = _P()
        _check(lib().hs_model_load(_enc(path), ctypes.byref(out)))
        return cls(out)

    @classmethod
    def from_basis(cls, template, vertices, joints, beta_sigma=None, metadata=None):
        """vertices: (K, M, 3) float64, joints: (K, 25, 3) float64."""
        vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        joints = np.ascontiguousarray(joints, dtype=np.float64)
        K = vertices.shape[0]
        pv, nv = _arr(vertices, np.float64, K * 3 * template.num_vertices, "vertices")
        pj, nj = _arr(joints, np.float64, K * 3 * HS_NUM_JOINTS, "joints")
        if beta_sigma is not None:
            beta_sigma = np.ascontiguousarray(beta_sigma, dtype=np.float64)
            ps, ns = _arr(beta_sigma, np.float64, K, "beta_sigma")
        else:
            ps, ns = None, 0
        out = _P()
        _check(lib().hs_model_create_from_basis(
            template.handle, K, pv, nv, pj, nj, ps, ns,
            metadata.encode() if metadata else None, ctypes.byref(out)))
        return cls(out)

    def save(self, path):
        _check(self._lib.hs_model_save(self.handle, _enc(path)))

    @property
    def num_vertices(self):
        return self._lib.hs_model_num_vertices(self.handle)

    @property
    def num_faces(self):
        return self._lib.hs_model_num_faces(self.handle)

    @property
    def num_joints(self):
        return self._lib.hs_model_num_joints(self.handle)

    @property
    def num_components(self):
        return self._lib.hs_model_num_components(self.handle)

    @property
    def num_pose_dofs(self):
        return self._lib.hs_model_num_pose_dofs(self.handle)

    def faces(self):
        f = np.zeros((self.num_faces, 3), dtype=np.int32)
        p, n = _arr(f, np.int32, name="faces")
        _check(self._lib.hs_model_get_faces(self.handle, p, n))
        return f

    def basis(self, k):
        """(vertices (M,3), joints (25,3)) of component k (0 = the mean)."""
        v = np.zeros((self.num_vertices, 3), dtype=np.float64)
        j = np.zeros((HS_NUM_JOINTS, 3), dtype=np.float64)
        pv, nv = _arr(v, np.float64)
        pj, nj = _arr(j, np.float64)
        _check(self._lib.hs_model_get_basis(self.handle, int(k), pv, nv, pj, nj))
        return v, j

    def skinning(self):
        """(joints (M,4) int32, weights (M,4) float64)."""
        M = self.num_vertices
        j = np.zeros((M, HS_MAX_INFLUENCES), dtype=np.int32)
        w = np.zeros((M, HS_MAX_INFLUENCES), dtype=np.float64)
        pj, nj = _arr(j, np.int32)
        pw, nw = _arr(w, np.float64)
        _check(self._lib.hs_model_get_skinning(self.handle, pj, nj, pw, nw))
        return j, w

    def beta_sigma(self):
        s = np.zeros(self.num_components, dtype=np.float64)
        p, n = _arr(s, np.float64)
        _check(self._lib.hs_model_get_beta_sigma(self.handle, p, n))
        return s

    def metadata(self):
        m = self._lib.hs_model_metadata(self.handle)
        return m.decode("utf-8", "replace") if m else ""

    def pose_dofs(self):
        """List of (name, joint, lower, upper)."""
        out = []
        name = _STR()
        joint = ctypes.c_int()
        lo = ctypes.c_double()
        hi = ctypes.c_double()
        for d in range(self.num_pose_dofs):
            _check(self._lib.hs_model_get_pose_dof(self.handle, d, ctypes.byref(name),
                                                   ctypes.byref(joint), ctypes.byref(lo),
                                                   ctypes.byref(hi)))
            out.append((name.value.decode(), joint.value, lo.value, hi.value))
        return out

    def default_beta(self):
        b = np.zeros(self.num_components, dtype=np.float64)
        b[0] = 1.0
        return b

    def pose(self, beta, theta):
        """(vertices (M,3), joints (25,3)) of shape beta posed by theta."""
        beta = np.asarray(beta)
        theta = np.asarray(theta)
        pb, nb = _arr(beta, np.float64, self.num_components, "beta")
        pt, nt = _arr(theta, np.float64, self.num_pose_dofs, "theta")
        v = np.zeros((self.num_vertices, 3), dtype=np.float64)
        j = np.zeros((HS_NUM_JOINTS, 3), dtype=np.float64)
        pv, nv = _arr(v, np.float64)
        pj, nj = _arr(j, np.float64)
        _check(self._lib.hs_model_pose(self.handle, pb, nb, pt, nt, pv, nv, pj, nj))
        return v, j

    def export_hand(self, path, beta, level=0, animation=False, morph_targets=False, fmt=0):
        beta = np.asarray(beta)
        pb, nb = _arr(beta, np.float64, self.num_components, "beta")
        opt = _options(hs_export_options, level=int(level), animation=int(bool(animation)),
                       morph_targets=int(bool(morph_targets)), format=int(fmt))
        _check(self._lib.hs_export_hand(self.handle, pb, nb, ctypes.byref(opt), _enc(path)))

    def export_model(self, path, level=0, animation=False, fmt=0):
        opt = _options(hs_export_options, level=int(level), animation=int(bool(animation)),
                       format=int(fmt))
        _check(self._lib.hs_export_model(self.handle, ctypes.byref(opt), _enc(path)))

    def limit_sample(self, control_points, density=2):
        """Dense limit-surface sample: (positions (n,3), normals (n,3))."""
        cp = np.asarray(control_points)
        pc, nc = _arr(cp, np.float64, 3 * self.num_vertices, "control_points")
        surf = _P()
        _check(self._lib.hs_surface_create(self.handle, ctypes.byref(surf)))
        try:
            count = _SZ()
            st = self._lib.hs_surface_sample(surf, pc, nc, int(density), 0, None, None, None,
                                             None, ctypes.byref(count))
            if st not in (HS_OK, 3):
                _check(st)
            n = count.value
            faces = np.zeros(n, dtype=np.int32)
            ab = np.zeros((n, 2), dtype=np.float64)
            pos = np.zeros((n, 3), dtype=np.float64)
            nor = np.zeros((n, 3), dtype=np.float64)
            _check(self._lib.hs_surface_sample(
                surf, pc, nc, int(density), n, _arr(faces, np.int32)[0], _arr(ab, np.float64)[0],
                _arr(pos, np.float64)[0], _arr(nor, np.float64)[0], ctypes.byref(count)))
            return pos, nor
        finally:
            self._lib.hs_surface_destroy(surf)


def write_mesh(path, vertices, faces):
    vertices = np.asarray(vertices)
    faces = np.asarray(faces)
    pv, nv = _arr(vertices, np.float64, name="vertices")
    pf, nf = _arr(faces, np.int32, name="faces")
    _check(lib().hs_mesh_write(_enc(path), pv, nv, pf, nf))


class ScanInfo:
    """hs_scan_info as a plain Python object."""

    def __init__(self, c):
        for name, _ in hs_scan_info._fields_:
            v = getattr(c, name)
            setattr(self, name, v.decode("utf-8", "replace") if isinstance(v, bytes) else v)

    def __repr__(self):
        return "ScanInfo(%s)" % ", ".join("%s=%r" % (k, v) for k, v in vars(self).items())


class Scan(_Handle):
    _destroy = "hs_scan_destroy"

    @classmethod
    def load(cls, path, max_points=0, keep_all=False, depth_min=0.0, depth_max=0.0):
        opt = _options(hs_scan_options, max_points=int(max_points), keep_all=int(bool(keep_all)),
                       depth_min=float(depth_min), depth_max=float(depth_max))
        out = _P()
        _check(lib().hs_scan_load(_enc(path), ctypes.byref(opt), ctypes.byref(out)))
        s = cls(out)
        s.path = os.fspath(path)
        return s

    @property
    def num_points(self):
        return int(self._lib.hs_scan_num_points(self.handle))

    def points(self, normals=False):
        n = self.num_points
        p = np.zeros((n, 3), dtype=np.float64)
        nr = np.zeros((n, 3), dtype=np.float64) if normals else None
        pp, np_ = _arr(p, np.float64)
        pn, nn = (_arr(nr, np.float64) if normals else (None, 0))
        _check(self._lib.hs_scan_get_points(self.handle, pp, np_, pn, nn))
        return (p, nr) if normals else p

    def info(self):
        i = hs_scan_info()
        _check(self._lib.hs_scan_get_info(self.handle, ctypes.byref(i)))
        return ScanInfo(i)

    def keypoints(self):
        xyz = np.zeros((HS_NUM_JOINTS, 3), dtype=np.float64)
        pr = np.zeros(HS_NUM_JOINTS, dtype=np.int32)
        _check(self._lib.hs_scan_get_keypoints(self.handle, _arr(xyz, np.float64)[0], xyz.size,
                                               _arr(pr, np.int32)[0], pr.size))
        return xyz, pr.astype(bool)


class Dataset(_Handle):
    _destroy = "hs_dataset_destroy"

    @classmethod
    def open(cls, folder):
        out = _P()
        _check(lib().hs_dataset_open(_enc(folder), ctypes.byref(out)))
        d = cls(out)
        d.folder = os.fspath(folder)
        return d

    @property
    def num_subjects(self):
        return self._lib.hs_dataset_num_subjects(self.handle)

    def num_frames(self, s):
        return self._lib.hs_dataset_num_frames(self.handle, int(s))

    def subject_name(self, s):
        r = self._lib.hs_dataset_subject_name(self.handle, int(s))
        if r is None:
            raise HandshapeError(2, "subject index %d out of range" % s)
        return os.fsdecode(r)

    def frame_path(self, s, f):
        r = self._lib.hs_dataset_frame_path(self.handle, int(s), int(f))
        if r is None:
            raise HandshapeError(2, "frame (%d, %d) out of range" % (s, f))
        return os.fsdecode(r)

    def subjects(self):
        """[(name, [frame paths])]"""
        return [(self.subject_name(s), [self.frame_path(s, f) for f in range(self.num_frames(s))])
                for s in range(self.num_subjects)]


def learn(dataset, components=0, iterations=0, rounds=0, robust_scale=0.0, max_points=0,
          method=0, threads=0, smoothness=0.0, learn_weights=False, progress=None):
    """hs_learn; `progress` a callable(info)->bool or a Progress. Returns a Model.
    Blocks (releases the GIL): call it on a worker thread for a responsive UI."""
    opt = _options(hs_learn_options, components=int(components), iterations=int(iterations),
                   rounds=int(rounds), robust_scale=float(robust_scale),
                   max_points=int(max_points), method=int(method), threads=int(threads),
                   smoothness=float(smoothness), learn_weights=int(bool(learn_weights)))
    adapter, cfn = _progress_arg(progress)
    out = _P()
    st = lib().hs_learn(dataset.handle, ctypes.byref(opt), cfn, None, ctypes.byref(out))
    _check_progress(st, adapter)
    return Model(out)


class Fit(_Handle):
    _destroy = "hs_fit_destroy"

    @classmethod
    def run(cls, model, frames, max_points=0, iterations=0, threads=0, progress=None):
        frames = [os.fspath(f) for f in frames]
        if not frames:
            raise HandshapeError(1, "no frames to fit")
        arr = (_STR * len(frames))(*[os.fsencode(f) for f in frames])
        opt = _options(hs_fit_options, max_points=int(max_points), iterations=int(iterations),
                       threads=int(threads))
        adapter, cfn = _progress_arg(progress)
        out = _P()
        st = lib().hs_fit_frames(model.handle, arr, len(frames), ctypes.byref(opt), cfn, None,
                                 ctypes.byref(out))
        _check_progress(st, adapter)
        f = cls(out)
        f.model = model  # keep the model alive as long as the fit
        f.frames = frames
        return f

    @property
    def num_frames(self):
        return self._lib.hs_fit_num_frames(self.handle)

    def beta(self):
        b = np.zeros(self.model.num_components, dtype=np.float64)
        _check(self._lib.hs_fit_get_beta(self.handle, _arr(b, np.float64)[0], b.size))
        return b

    def pose(self, frame):
        t = np.zeros(self.model.num_pose_dofs, dtype=np.float64)
        _check(self._lib.hs_fit_get_pose(self.handle, int(frame), _arr(t, np.float64)[0], t.size))
        return t

    def frame_error(self, frame):
        mean, med, p95 = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
        n = _SZ()
        _check(self._lib.hs_fit_get_frame_error(self.handle, int(frame), ctypes.byref(mean),
                                                ctypes.byref(med), ctypes.byref(p95),
                                                ctypes.byref(n)))
        return {"mean": mean.value, "median": med.value, "p95": p95.value, "num_points": n.value}

    def frame_use(self, frame):
        """The frame's points the fit used and their distances to it (m), and
        those it set aside: matched beyond the wrist opening (the forearm's)
        or to surface facing away from the camera (hs_fit_get_frame_use)."""
        used, wrist, far = _SZ(), _SZ(), _SZ()
        mean, med, p95 = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
        _check(self._lib.hs_fit_get_frame_use(self.handle, int(frame), ctypes.byref(used), ctypes.byref(wrist),
                                              ctypes.byref(far), ctypes.byref(mean), ctypes.byref(med),
                                              ctypes.byref(p95)))
        return {"num_used": used.value, "beyond_wrist": wrist.value, "far_side": far.value,
                "mean": mean.value, "median": med.value, "p95": p95.value}

    def keypoint_error(self):
        """The keypoints against the fitted joints: RMS (m), how many, and the
        factor their weight took for their measured noise (1: as tuned)."""
        rms, factor, n = ctypes.c_double(), ctypes.c_double(), ctypes.c_int()
        _check(self._lib.hs_fit_get_keypoint_error(self.handle, ctypes.byref(rms), ctypes.byref(n),
                                                   ctypes.byref(factor)))
        return {"rms": rms.value, "count": n.value, "weight_factor": factor.value}

    def keypoint_weights(self, frame):
        """How much the fit trusted the frame's keypoints: (25 weights in joint
        order: 1 trusted, below 1 weighed down as a tracker's gross error, 0
        absent; how many were weighed below 1/2)."""
        w = np.zeros(25, dtype=np.float64)
        n = ctypes.c_int()
        _check(self._lib.hs_fit_get_keypoint_weights(self.handle, int(frame), _arr(w, np.float64)[0], w.size,
                                                     ctypes.byref(n)))
        return w, n.value

    def restarted(self, frame):
        """True if the frame's pose fit was stuck with the hand turned and the
        fit kept another start (hs_fit_get_frame_restarted)."""
        r = ctypes.c_int()
        _check(self._lib.hs_fit_get_frame_restarted(self.handle, int(frame), ctypes.byref(r)))
        return bool(r.value)

    def posed_mesh(self, frame):
        """(vertices (M,3) camera frame, mirrored bool)."""
        v = np.zeros((self.model.num_vertices, 3), dtype=np.float64)
        m = ctypes.c_int()
        _check(self._lib.hs_fit_get_posed_mesh(self.handle, int(frame), _arr(v, np.float64)[0],
                                               v.size, ctypes.byref(m)))
        return v, bool(m.value)

    def write_report(self, path):
        _check(self._lib.hs_fit_write_report(self.handle, self.model.handle, _enc(path)))


def synth_dataset(folder, subjects=3, frames_per_subject=2, seed=1, clean=False, width=0,
                  height=0, fx=0.0, fy=0.0, full_visibility=False, progress=None, **kw):
    """hs_synth_dataset: a synthetic dataset in `folder` (for tests and demos)."""
    opt = _options(hs_synth_options, subjects=int(subjects),
                   frames_per_subject=int(frames_per_subject), seed=int(seed),
                   clean=int(bool(clean)), width=int(width), height=int(height), fx=float(fx),
                   fy=float(fy), full_visibility=int(bool(full_visibility)), **kw)
    adapter, cfn = _progress_arg(progress)
    st = lib().hs_synth_dataset(_enc(folder), ctypes.byref(opt), cfn, None)
    _check_progress(st, adapter)
