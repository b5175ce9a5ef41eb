"""Operators of the add-on. Every library error reaches the user through
self.report({'ERROR'}, ...) and the operator returns {'CANCELLED'}."""

import json
import os
import tempfile
import threading
import time

import bpy
import numpy as np
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       IntProperty, StringProperty)
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import binding, scene_build

# ---------------------------------------------------------------------------
# Library state and the model cache
# ---------------------------------------------------------------------------

library_error = ""  # set by __init__.register when the library cannot be loaded
_models = {}        # abs path ("" = template) -> (mtime, binding.Model)


def library_ok():
    return not library_error


def get_model(path):
    """The model at `path` ('' = the template), cached while the file is unchanged."""
    key = bpy.path.abspath(path) if path else ""
    mtime = os.path.getmtime(key) if key and os.path.exists(key) else 0
    hit = _models.get(key)
    if hit is not None and hit[0] == mtime and not hit[1].closed:
        return hit[1]
    model = binding.Model.load(key) if key else binding.Model.template()
    old = _models.pop(key, None)
    if old is not None:
        old[1].close()
    _models[key] = (mtime, model)
    return model


def clear_models():
    for _mt, m in _models.values():
        m.close()
    _models.clear()


def _props(context):
    return context.scene.handshape


def _hand_object(context):
    """The model hand to act on: the active object if it is a model hand, else
    the one recorded in the scene."""
    obj = context.active_object
    if obj is not None and obj.get(scene_build.PROP_KIND) == "model_hand":
        return obj
    if obj is not None and obj.type == 'ARMATURE':
        for child in obj.children:
            if child.get(scene_build.PROP_KIND) == "model_hand":
                return child
    return bpy.data.objects.get(_props(context).hand_object)


def _scan_objects(context):
    return [o for o in context.selected_objects if scene_build.is_scan(o)]


class _LibraryOperator:
    @classmethod
    def poll(cls, context):
        if not library_ok():
            cls.poll_message_set(library_error)
            return False
        return True


# ---------------------------------------------------------------------------
# 1. Import scans
# ---------------------------------------------------------------------------

class HANDSHAPE_OT_import_scans(_LibraryOperator, bpy.types.Operator, ImportHelper):
    """Import handshape depth scans (JSON sidecars) as point clouds with cameras"""
    bl_idname = "handshape.import_scans"
    bl_label = "Handshape scans (.json)"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement,
                              options={'HIDDEN', 'SKIP_SAVE'})
    directory: StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})
    max_points: IntProperty(name="Max points", default=0, min=0, max=1000000,
                            description="Points per frame (0: library default, 1000)")
    raw: BoolProperty(name="Raw points", default=False,
                      description="Every back-projected pixel: no segmentation or subsampling")

    def execute(self, context):
        paths = []
        if self.files and any(f.name for f in self.files):
            paths = [os.path.join(self.directory, f.name) for f in self.files if f.name]
        elif self.filepath:
            paths = [self.filepath]
        if not paths:
            self.report({'ERROR'}, "No scan files given")
            return {'CANCELLED'}
        t0 = time.perf_counter()
        objs, errors = scene_build.import_scans(paths, max_points=self.max_points,
                                                keep_all=self.raw)
        return _finish_import(self, objs, errors, t0)


class HANDSHAPE_OT_import_dataset(_LibraryOperator, bpy.types.Operator):
    """Import every frame of a handshape dataset folder (one collection per subject)"""
    bl_idname = "handshape.import_dataset"
    bl_label = "Import Dataset Folder"
    bl_options = {'REGISTER', 'UNDO'}

    directory: StringProperty(name="Dataset folder", subtype='DIR_PATH')
    max_points: IntProperty(name="Max points", default=0, min=0, max=1000000)
    raw: BoolProperty(name="Raw points", default=False)

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        folder = bpy.path.abspath(self.directory)
        t0 = time.perf_counter()
        try:
            objs, errors = scene_build.import_dataset(folder, max_points=self.max_points,
                                                      keep_all=self.raw)
        except binding.HandshapeError as e:
            self.report({'ERROR'}, "Cannot open dataset: %s" % e)
            return {'CANCELLED'}
        return _finish_import(self, objs, errors, t0)


def _finish_import(op, objs, errors, t0):
    dt = time.perf_counter() - t0
    for path, msg in errors:
        print("handshape: cannot import %s: %s" % (path, msg))
    if not objs:
        op.report({'ERROR'}, "No scan imported: " + "; ".join(m for _p, m in errors[:3]))
        return {'CANCELLED'}
    if errors:
        op.report({'WARNING'}, "%d of %d frames failed (first: %s)"
                  % (len(errors), len(errors) + len(objs), errors[0][1]))
    op.report({'INFO'}, "Imported %d frames in %.2f s" % (len(objs), dt))
    return {'FINISHED'}


# ---------------------------------------------------------------------------
# 2. Model
# ---------------------------------------------------------------------------

def load_model_into_scene(context, path, subdivision=True, levels=None):
    model = get_model(path)
    name = "Handshape " + (os.path.splitext(os.path.basename(path))[0] if path else "template")
    props = _props(context)
    obj, rig = scene_build.build_model_hand(model, model_path=path, name=name, subdivision=subdivision,
                                            levels=levels if levels else props.subdivision_levels)
    props.model_path = path
    props.hand_object = obj.name
    for o in context.selected_objects:
        o.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    return obj, rig, model


class _PreviewOptions:
    """The preview options of the operators that build a model hand."""
    subdivision: BoolProperty(name="Subdivision preview", default=True)
    levels: IntProperty(name="Levels", default=0, min=0, max=4,
                        description="Preview subdivision levels (0: the panel's setting)")


class HANDSHAPE_OT_load_model(_PreviewOptions, _LibraryOperator, bpy.types.Operator, ImportHelper):
    """Load a handshape model (.hsm): mean hand, shape keys per mode, armature"""
    bl_idname = "handshape.load_model"
    bl_label = "Load Model (.hsm)"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".hsm"
    filter_glob: StringProperty(default="*.hsm", options={'HIDDEN'})

    def execute(self, context):
        path = bpy.path.abspath(self.filepath)
        try:
            obj, _rig, model = load_model_into_scene(context, path, self.subdivision, self.levels)
        except binding.HandshapeError as e:
            self.report({'ERROR'}, "Cannot load model: %s" % e)
            return {'CANCELLED'}
        self.report({'INFO'}, "Loaded %s: %d vertices, K = %d"
                    % (os.path.basename(path), model.num_vertices, model.num_components))
        return {'FINISHED'}


class HANDSHAPE_OT_load_template(_PreviewOptions, _LibraryOperator, bpy.types.Operator):
    """Build the built-in template hand (K = 1: no shape modes)"""
    bl_idname = "handshape.load_template"
    bl_label = "Load Template"
    bl_options = {'REGISTER', 'UNDO'}


    def execute(self, context):
        try:
            load_model_into_scene(context, "", self.subdivision, self.levels)
        except binding.HandshapeError as e:
            self.report({'ERROR'}, "Cannot build the template: %s" % e)
            return {'CANCELLED'}
        return {'FINISHED'}


class _HandOperator(_LibraryOperator):
    @classmethod
    def poll(cls, context):
        if not super().poll(context):
            return False
        obj = _hand_object(context)
        if obj is None or not scene_build.mode_keys(obj):
            cls.poll_message_set("Load a model with shape modes (K > 1) first")
            return False
        return True


class HANDSHAPE_OT_reset_shape(_HandOperator, bpy.types.Operator):
    """Set every shape mode to 0 (the mean hand)"""
    bl_idname = "handshape.reset_shape"
    bl_label = "Reset Shape"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        obj = _hand_object(context)
        scene_build.set_shape(obj, [0.0] * len(scene_build.mode_keys(obj)))
        return {'FINISHED'}


class HANDSHAPE_OT_random_shape(_HandOperator, bpy.types.Operator):
    """Draw a random hand from the model's prior (beta_k ~ N(0, sigma_k), clipped to 3 sigma)"""
    bl_idname = "handshape.random_shape"
    bl_label = "Random Shape"
    bl_options = {'REGISTER', 'UNDO'}

    seed: IntProperty(name="Seed", default=0, min=0, description="0: a new random hand each time")

    def execute(self, context):
        obj = _hand_object(context)
        rng = np.random.default_rng(self.seed if self.seed else None)
        n = len(scene_build.mode_keys(obj))
        # a key value of 1 is 3 sigma, so N(0, sigma) is N(0, 1/3) in key units
        scene_build.set_shape(obj, np.clip(rng.normal(0.0, 1.0 / 3.0, n), -1.0, 1.0))
        return {'FINISHED'}


class HANDSHAPE_OT_animate_modes(_HandOperator, bpy.types.Operator):
    """Keyframe a sweep of each shape mode in turn, -3 sigma to +3 sigma"""
    bl_idname = "handshape.animate_modes"
    bl_label = "Animate Modes"
    bl_options = {'REGISTER', 'UNDO'}

    frames_per_mode: IntProperty(name="Frames per mode", default=40, min=4, max=1000)

    def execute(self, context):
        obj = _hand_object(context)
        start = context.scene.frame_start
        end = scene_build.animate_modes(obj, start=start, step=max(2, self.frames_per_mode // 2))
        context.scene.frame_end = end
        return {'FINISHED'}


class HANDSHAPE_OT_build_inspector(_HandOperator, bpy.types.Operator):
    """Build the shape-mode inspector beside the model hand: one row per mode, columns
    at -3 sigma / mean / +3 sigma, and an orthographic camera framing the grid"""
    bl_idname = "handshape.build_inspector"
    bl_label = "Build Mode Grid"
    bl_options = {'REGISTER', 'UNDO'}

    labels: BoolProperty(name="Labels", default=True,
                         description="Text objects naming the rows (modes) and columns")
    set_camera: BoolProperty(
        name="Set scene camera", default=True,
        description="Make the grid's camera the scene camera and set the render height "
                    "from the width to the grid's aspect")

    def execute(self, context):
        hand = _hand_object(context)
        t0 = time.perf_counter()
        copies, cam, (w, h) = scene_build.build_inspector(hand, labels=self.labels, camera=True)
        if self.set_camera and cam is not None:
            scene = context.scene
            scene.camera = cam
            if w > 0 and h > 0:
                scene.render.resolution_y = max(4, int(round(scene.render.resolution_x * h / w)))
        self.report({'INFO'}, "Mode grid: %d modes x 3 in %.2f s"
                    % (len(copies) // 3, time.perf_counter() - t0))
        return {'FINISHED'}


# ---------------------------------------------------------------------------
# 3. Learn
# ---------------------------------------------------------------------------

def learn_collections(context):
    """Subject collections of imported scans that are ticked for learning."""
    return [c for c in bpy.data.collections
            if c.get(scene_build.PROP_SUBJECT_DIR) and c.handshape_learn]


def make_learn_dataset(collections):
    """A dataset folder for hs_learn holding exactly the chosen subjects: the
    recorded dataset folder itself when every subject of it is chosen,
    otherwise a temporary folder of symbolic links to the subject folders.
    Returns (folder, tmpdir or None)."""
    dirs = sorted({os.path.abspath(c[scene_build.PROP_SUBJECT_DIR]) for c in collections})
    datasets = {c.get(scene_build.PROP_DATASET) for c in collections}
    if len(datasets) == 1 and None not in datasets:
        folder = list(datasets)[0]
        try:
            with binding.Dataset.open(folder) as ds:
                all_dirs = sorted(os.path.abspath(os.path.dirname(ds.frame_path(s, 0)))
                                  for s in range(ds.num_subjects))
            if all_dirs == dirs:
                return folder, None
        except binding.HandshapeError:
            pass
    tmp = tempfile.mkdtemp(prefix="handshape_learn_")
    used = set()
    for i, d in enumerate(dirs):
        name = os.path.basename(d)
        if name in used:
            name = "%s_%d" % (name, i)
        used.add(name)
        os.symlink(d, os.path.join(tmp, name))
    return tmp, tmp


def _output_path(path):
    """Absolute output path; '//' paths of an unsaved .blend go to the temporary folder."""
    if not path or (path.startswith("//") and not bpy.data.filepath):
        name = os.path.basename(path[2:] if path.startswith("//") else path) or "handshape_learned.hsm"
        return os.path.join(tempfile.gettempdir(), name)
    path = bpy.path.abspath(path)
    if not os.path.isdir(os.path.dirname(path) or "."):
        raise OSError("the folder of %s does not exist" % path)
    return path


UI_UPDATE_INTERVAL = 0.5   # s: shortest time between two progress redraws while learning
MODAL_TICK = 0.1           # s: the learn operator's modal timer


class HANDSHAPE_OT_learn(_LibraryOperator, bpy.types.Operator):
    """Learn a model from the ticked subject collections (hs_learn). Runs on a worker
    thread with progress in the panel and status bar; Esc cancels"""
    bl_idname = "handshape.learn"
    bl_label = "Learn Model"
    bl_options = {'REGISTER', 'UNDO'}

    components: IntProperty(name="Components (K)", default=4, min=1, max=64,
                            description="Shape components including the mean")
    iterations: IntProperty(name="Iterations", default=10, min=1, max=1000)
    rounds: IntProperty(name="Rounds", default=1, min=1, max=100)
    robust_scale: FloatProperty(name="Robust scale (m)", default=0.0025, min=0.0001, max=1.0,
                                precision=4, unit='LENGTH')
    max_points: IntProperty(name="Points per frame", default=1000, min=10, max=100000)
    learn_weights: BoolProperty(name="Learn skin weights", default=False,
                                description="Learn the skinning weights too, held near the template's "
                                            "(default: keep the template's)")
    threads: IntProperty(name="Threads", default=2, min=1, max=64)
    filepath: StringProperty(name="Output", subtype='FILE_PATH', default="",
                             description="Where to save the model (empty: the panel's setting)")
    build_hand: BoolProperty(name="Load result", default=True,
                             description="Load the learned model into the scene")

    _thread = None

    @classmethod
    def poll(cls, context):
        if not super().poll(context):
            return False
        if _props(context).learn_running:
            cls.poll_message_set("Learning is already running")
            return False
        if len(learn_collections(context)) < 2:
            cls.poll_message_set("Import scans of at least 2 subjects and tick them")
            return False
        return True

    def _prepare(self, context):
        colls = learn_collections(context)
        self.folder, self.tmpdir = make_learn_dataset(colls)
        self.out_path = _output_path(self.filepath or _props(context).learn_output)
        self.progress = binding.Progress()
        self.result = None
        self.error = None
        self.t0 = time.perf_counter()
        # what the worker thread reads: plain Python values, no RNA access off the
        # main thread (a name without a leading '_' on an operator goes through RNA)
        self._job = dict(folder=self.folder, out_path=self.out_path, progress=self.progress,
                         options=dict(components=self.components, iterations=self.iterations,
                                      rounds=self.rounds, robust_scale=self.robust_scale,
                                      max_points=self.max_points, learn_weights=self.learn_weights,
                                      threads=self.threads))
        self._outcome = {}

    def _run(self, background=False):
        """Learn and save; the result or the error goes to self._outcome (read by
        _finish on the main thread)."""
        job, outcome = self._job, self._outcome
        if background:
            _lower_thread_priority()
        try:
            with binding.Dataset.open(job["folder"]) as ds:
                model = binding.learn(ds, progress=job["progress"], **job["options"])
            try:
                model.save(job["out_path"])
            finally:
                model.close()
            outcome["result"] = job["out_path"]
        except Exception as e:  # library errors, and no unexpected error may vanish silently
            outcome["error"] = e

    def _finish(self, context):
        self.result = self._outcome.get("result")
        self.error = self._outcome.get("error")
        props = _props(context)
        props.learn_running = False
        props.learn_cancel = False
        _tag_sidebar_redraw(context)  # the panels' normal layout again
        if self.tmpdir:
            import shutil
            shutil.rmtree(self.tmpdir, ignore_errors=True)
        dt = time.perf_counter() - self.t0
        if self.error is not None:
            cancelled = isinstance(self.error, binding.HandshapeError) and self.error.cancelled
            props.learn_status = "Cancelled" if cancelled else "Failed: %s" % self.error
            self.report({'WARNING'} if cancelled else {'ERROR'},
                        "Learning cancelled" if cancelled else "Learning failed: %s" % self.error)
            return {'CANCELLED'}
        props.learn_progress = 1.0
        props.learn_status = "Done in %.1f s: %s" % (dt, self.result)
        if self.build_hand:
            try:
                load_model_into_scene(context, self.result, props.subdivision_preview)
            except binding.HandshapeError as e:
                self.report({'ERROR'}, "Learned, but cannot load %s: %s" % (self.result, e))
                return {'CANCELLED'}
        props.model_path = self.result
        self.report({'INFO'}, "Learned model saved to %s (%.1f s)" % (self.result, dt))
        return {'FINISHED'}

    def execute(self, context):
        """Blocking path (background mode, scripts)."""
        try:
            self._prepare(context)
        except (OSError, binding.HandshapeError) as e:
            self.report({'ERROR'}, "Cannot prepare the dataset: %s" % e)
            return {'CANCELLED'}
        props = _props(context)
        props.learn_running = True
        props.learn_status = "Learning (blocking)"
        self._run()
        return self._finish(context)

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        self._shown = None     # the last report shown
        self._shown_at = 0.0
        self._panel_due = False  # the sidebar is to be redrawn at the next modal tick
        try:
            self._prepare(context)
        except (OSError, binding.HandshapeError) as e:
            self.report({'ERROR'}, "Cannot prepare the dataset: %s" % e)
            return {'CANCELLED'}
        props = _props(context)
        props.learn_running = True
        props.learn_cancel = False
        props.learn_progress = 0.0
        props.learn_status = "Starting"
        # The panels switch to their minimal layout now; the worker starts at the
        # first modal tick, after that redraw, so that the redraw does not compete
        # with the start of learning (loading the dataset) for the cores.
        _tag_sidebar_redraw(context)
        self._thread = threading.Thread(target=self._run, kwargs={"background": True},
                                        name="handshape-learn", daemon=True)
        self._started = False
        wm = context.window_manager
        self._timer = wm.event_timer_add(MODAL_TICK, window=context.window)
        wm.progress_begin(0.0, 1.0)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        props = _props(context)
        if (event.type == 'ESC' and event.value == 'PRESS') or props.learn_cancel:
            if not self.progress.cancel_requested:
                self.progress.cancel()
                props.learn_status = "Cancelling..."
                _tag_sidebar_redraw(context)
        if event.type == 'TIMER':
            # Show the latest report (the worker's callback keeps it in
            # progress.last) when it is new, at most every UI_UPDATE_INTERVAL, and
            # redraw only the sidebar and the status bar: each redraw blocks the UI
            # thread, and under software OpenGL (Xvfb / llvmpipe) one costs 50-140 ms
            # for the sidebar and 0.2-0.9 s for the 3D viewport (docs/blender.md).
            # The status bar and the sidebar are redrawn at two successive modal
            # ticks, not together: one frame costs roughly the sum of its regions
            # plus a fixed cost, so two smaller frames keep the longest UI stall
            # shorter than one frame with both.
            if not self._started:
                self._started = True
                self._thread.start()
                return {'PASS_THROUGH'}
            last = self.progress.last
            now = time.perf_counter()
            if self._panel_due:
                self._panel_due = False
                _tag_sidebar_redraw(context)
            elif (last is not None and last is not self._shown
                    and now - self._shown_at >= UI_UPDATE_INTERVAL):
                self._shown, self._shown_at = last, now
                frac = _progress_fraction(last)
                props.learn_progress = frac
                if not self.progress.cancel_requested:
                    props.learn_status = _report_text(last)
                context.window_manager.progress_update(frac)
                if context.workspace:
                    context.workspace.status_text_set(_status_bar_text(props.learn_status))
                self._panel_due = True
            if not self._thread.is_alive():
                wm = context.window_manager
                wm.event_timer_remove(self._timer)
                wm.progress_end()
                if context.workspace:
                    context.workspace.status_text_set(None)
                return self._finish(context)
        return {'PASS_THROUGH'}

    def cancel(self, context):
        """Blender ends the modal operator (a file is loaded, the window closes):
        stop learning; the worker ends at the library's next progress report."""
        self.progress.cancel()
        if not self._started and self.tmpdir:  # the worker never started: nothing reads it
            import shutil
            shutil.rmtree(self.tmpdir, ignore_errors=True)
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        props = _props(context)
        props.learn_running = False
        props.learn_status = "Cancelled"
        _tag_sidebar_redraw(context)


def _report_text(last):
    """A progress report (binding.Progress.last) as the panel's status line."""
    return "%s %d/%d  cost %.4g  %.1f s" % (last["stage"], last["step"], last["total"],
                                            last["cost"], last["elapsed"])


def _status_bar_text(status):
    return "Handshape learning: " + status + "  (Esc to cancel)"


def _tag_sidebar_redraw(context):
    """Redraw the sidebar (N panel) of every 3D viewport, not the viewport itself."""
    for win in context.window_manager.windows:
        for area in win.screen.areas:
            if area.type == 'VIEW_3D':
                for region in area.regions:
                    if region.type == 'UI':
                        region.tag_redraw()


def _lower_thread_priority(increment=10):
    """Lower the calling thread's CPU priority (Linux: the nice value is per
    thread; threads it starts, such as the solver's, inherit it), so that
    Blender's UI thread and the OpenGL driver's threads win the cores while
    learning runs in the background. No-op where unsupported."""
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid)
                                                + increment))
    except (AttributeError, OSError):
        pass


def _progress_fraction(p):
    n = max(1, p["num_stages"])
    inner = (p["step"] / p["total"]) if p["total"] > 0 else 0.0
    return min(1.0, (p["stage_index"] + min(1.0, inner)) / n)


class HANDSHAPE_OT_learn_cancel(bpy.types.Operator):
    """Cancel the running learning at its next progress report"""
    bl_idname = "handshape.learn_cancel"
    bl_label = "Cancel Learning"

    @classmethod
    def poll(cls, context):
        return _props(context).learn_running

    def execute(self, context):
        _props(context).learn_cancel = True
        return {'FINISHED'}


# ---------------------------------------------------------------------------
# 4. Fit
# ---------------------------------------------------------------------------

class HANDSHAPE_OT_fit(_LibraryOperator, bpy.types.Operator):
    """Fit the active model to the selected scans of one user (hs_fit_frames): a posed
    hand on each scan and a residual heatmap on its points"""
    bl_idname = "handshape.fit"
    bl_label = "Fit Selected Scans"
    bl_options = {'REGISTER', 'UNDO'}

    # An artist fits a user once, so the defaults buy accuracy with time: 3000
    # points per frame fit held-out hands 0.04-0.08 mm closer than the
    # library's 1000 (standard joint model, 2 frames: 1.263 -> 1.183 mm) in
    # ~0.35 s instead of ~0.11; 5000 are no better. One iteration per round
    # is the library's own: 10 gained 0.016 mm at twice the time
    # (docs/learning.md, "Points per frame in the fit").
    iterations: IntProperty(name="Iterations", default=1, min=1, max=1000,
                            description="Solver iterations per round (1, the library's default; more "
                                        "cost time for little)")
    max_points: IntProperty(name="Points per frame", default=3000, min=10, max=100000,
                            description="Scan points per frame the fit uses: more fit more closely, "
                                        "up to ~3000 (1000, the library's default, is ~3x faster)")

    @classmethod
    def poll(cls, context):
        if not super().poll(context):
            return False
        if not _scan_objects(context):
            cls.poll_message_set("Select imported scan objects")
            return False
        return True

    def execute(self, context):
        props = _props(context)
        scans = _scan_objects(context)
        subjects = {o.get(scene_build.PROP_SUBJECT) for o in scans}
        if len(subjects) > 1:
            self.report({'WARNING'}, "Fitting one shape to scans of %d subjects" % len(subjects))
        missing = [o[scene_build.PROP_SCAN] for o in scans
                   if not os.path.isfile(o[scene_build.PROP_SCAN])]
        if missing:
            self.report({'ERROR'}, "Scan file missing: %s" % missing[0])
            return {'CANCELLED'}
        try:
            model = get_model(props.model_path)
            t0 = time.perf_counter()
            fit = binding.Fit.run(model, [o[scene_build.PROP_SCAN] for o in scans],
                                  max_points=self.max_points, iterations=self.iterations)
            dt = time.perf_counter() - t0
            with fit:
                hands = scene_build.build_fit(fit, model, scans, model_path=props.model_path,
                                              heat_max_mm=props.heat_max_mm)
                beta = fit.beta()
                # the residual of the points the fit used: the forearm's and the
                # far side's, set aside, would read as a bad fit
                uses = [fit.frame_use(i) for i in range(fit.num_frames)]
                errs = [u["mean"] * 1e3 for u in uses]
                aside = sum(u["beyond_wrist"] + u["far_side"] for u in uses)
                total = sum(fit.frame_error(i)["num_points"] for i in range(fit.num_frames))
                kp = fit.keypoint_error()
                distrusted = sum(fit.keypoint_weights(i)[1] for i in range(fit.num_frames))
                restarted = sum(fit.restarted(i) for i in range(fit.num_frames))
        except binding.HandshapeError as e:
            self.report({'ERROR'}, "Fit failed: %s" % e)
            return {'CANCELLED'}
        props.last_fit_beta = json.dumps([float(b) for b in beta])
        props.last_fit_summary = "%d frames, mean residual %s mm, %.2f s" % (
            len(scans), ", ".join("%.2f" % e for e in errs), dt)
        if aside:
            # points beyond the wrist (the forearm) or hidden from the camera
            props.last_fit_summary += "; %d of %d points set aside" % (aside, total)
        if kp["count"] and kp["weight_factor"] != 1.0:
            # the user's tracker is noisier (or better) than the weight's tuning
            props.last_fit_summary += "; keypoints %.0f mm RMS, weighed x%.2f" % (
                kp["rms"] * 1e3, kp["weight_factor"])
        if distrusted:
            # a tracker's gross errors (a lost finger), weighed down
            props.last_fit_summary += "; %d keypoint%s distrusted" % (distrusted, "s" if distrusted > 1 else "")
        if restarted:
            # frames whose pose fit was stuck with the hand turned, refitted from another start
            props.last_fit_summary += "; %d frame%s refitted from another start" % (restarted, "s" if restarted > 1 else "")
        for o in context.selected_objects:
            o.select_set(False)
        for h in hands:
            h.select_set(True)
        context.view_layer.objects.active = hands[0]
        self.report({'INFO'}, "Fitted " + props.last_fit_summary)
        return {'FINISHED'}


# ---------------------------------------------------------------------------
# 5. Export
# ---------------------------------------------------------------------------

def export_beta(context, model, source):
    """(beta, description) from the chosen source."""
    K = model.num_components
    obj = context.active_object
    props = _props(context)
    if source in ('AUTO', 'OBJECT') and obj is not None and obj.get(scene_build.PROP_BETA):
        beta = np.array(list(obj[scene_build.PROP_BETA]), dtype=np.float64)
        if len(beta) == K:
            return beta, "fitted hand %s" % obj.name
    if source in ('AUTO', 'FIT') and props.last_fit_beta:
        beta = np.array(json.loads(props.last_fit_beta), dtype=np.float64)
        if len(beta) == K:
            return beta, "last fit"
        if source == 'FIT':
            raise binding.HandshapeError(1, "the last fit has %d components, the model %d"
                                         % (len(beta), K))
    if source in ('AUTO', 'SHAPE_KEYS'):
        hand = _hand_object(context)
        if hand is not None:
            return scene_build.beta_from_shape_keys(hand, K), "shape keys of %s" % hand.name
    if source == 'FIT':
        raise binding.HandshapeError(1, "no fit in this scene yet")
    return model.default_beta(), "mean hand"


class HANDSHAPE_OT_export_hand(_LibraryOperator, bpy.types.Operator, ExportHelper):
    """Export the personalized hand as a rigged, skinned glTF (hs_export_hand)"""
    bl_idname = "handshape.export_hand"
    bl_label = "Handshape hand (.glb)"
    bl_options = {'REGISTER'}

    filename_ext = ".glb"
    filter_glob: StringProperty(default="*.glb;*.gltf", options={'HIDDEN'})
    source: EnumProperty(
        name="Shape", default='AUTO',
        items=[('AUTO', "Automatic", "The active fitted hand, else the last fit, else the "
                "shape keys of the model hand"),
               ('FIT', "Last fit", "The beta of the last fit"),
               ('SHAPE_KEYS', "Shape keys", "The shape-key values of the model hand"),
               ('OBJECT', "Active fitted hand", "The beta stored on the active fitted hand")])
    level: IntProperty(name="Subdivision level", default=2, min=-1, max=4,
                       description="Loop subdivisions (-1: the control mesh at its limit)")
    animation: BoolProperty(name="Preview animation", default=False)
    morph_targets: BoolProperty(name="Shape modes as morph targets", default=False)

    def execute(self, context):
        props = _props(context)
        path = bpy.path.abspath(self.filepath)
        try:
            model = get_model(props.model_path)
            beta, what = export_beta(context, model, self.source)
            t0 = time.perf_counter()
            model.export_hand(path, beta, level=self.level if self.level else 2,
                              animation=self.animation, morph_targets=self.morph_targets)
        except binding.HandshapeError as e:
            self.report({'ERROR'}, "Export failed: %s" % e)
            return {'CANCELLED'}
        self.report({'INFO'}, "Exported %s (%s) in %.2f s" % (path, what, time.perf_counter() - t0))
        return {'FINISHED'}


# ---------------------------------------------------------------------------

def menu_import(self, context):
    self.layout.operator(HANDSHAPE_OT_import_scans.bl_idname, text="Handshape scans (.json)")
    self.layout.operator(HANDSHAPE_OT_import_dataset.bl_idname, text="Handshape dataset folder")
    self.layout.operator(HANDSHAPE_OT_load_model.bl_idname, text="Handshape model (.hsm)")


def menu_export(self, context):
    self.layout.operator(HANDSHAPE_OT_export_hand.bl_idname, text="Handshape hand (.glb)")


classes = (
    HANDSHAPE_OT_import_scans, HANDSHAPE_OT_import_dataset, HANDSHAPE_OT_load_model,
    HANDSHAPE_OT_load_template, HANDSHAPE_OT_reset_shape, HANDSHAPE_OT_random_shape,
    HANDSHAPE_OT_animate_modes, HANDSHAPE_OT_build_inspector, HANDSHAPE_OT_learn,
    HANDSHAPE_OT_learn_cancel, HANDSHAPE_OT_fit,
    HANDSHAPE_OT_export_hand,
)


@bpy.app.handlers.persistent
def _clear_stale_learn_state(_dummy=None):
    """After a file is loaded no learn job runs for it (Blender ended the modal
    operator of the previous file); a .blend saved while learning ran still has
    learn_running set, which would keep the panels in their minimal layout and
    the Learn operator disabled."""
    for scene in bpy.data.scenes:
        props = getattr(scene, "handshape", None)
        if props is not None and props.learn_running:
            props.learn_running = False
            props.learn_cancel = False
            props.learn_status = "Interrupted (the file was saved while learning ran)"


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)
    bpy.app.handlers.load_post.append(_clear_stale_learn_state)


def unregister():
    if _clear_stale_learn_state in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_clear_stale_learn_state)
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
    clear_models()
