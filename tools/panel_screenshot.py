"""Screenshot of the add-on's sidebar panel in the real Blender UI (run under Xvfb
by tools/panel_screenshot.sh, which documents the command).

    blender --factory-startup --python-exit-code 1 \
        --python tools/panel_screenshot.py -- ADDON_ZIP OUT.png

Installs the add-on, then, as a user would through the panel's operators:
imports a small synthetic dataset (3 subjects x 2 frames), learns a K = 4 model
from it, draws a random hand, fits the model to one subject's scans, and frames
the model hand from the back. Opens the sidebar, brings the "Handshape" tab to
the front (mouse wheel over the tab strip) and widens the sidebar (dragging its
edge), both with real X events from xdotool as Blender 3.4 has no API for them,
and saves a
screenshot of the 3D viewport area with its sidebar to OUT.png. Exits 0 on
success, 1 otherwise.
"""

import os
import sys
import tempfile
import time

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))
import run_blender_tests  # noqa: E402  (install helper)
import xvfb_ui  # noqa: E402


def steps(out):
    from handshape import binding
    scene = bpy.context.scene
    props = scene.handshape
    for obj in list(bpy.data.objects):  # the factory cube, light and camera
        bpy.data.objects.remove(obj)
    work = tempfile.mkdtemp(prefix="handshape_panel_")
    data = os.path.join(work, "scans")
    binding.synth_dataset(data, subjects=3, frames_per_subject=2, seed=5, clean=True)
    with xvfb_ui.override():
        assert bpy.ops.handshape.import_dataset(directory=data, max_points=400) == {'FINISHED'}
        props.learn_output = os.path.join(work, "hands_k4.hsm")
        assert bpy.ops.handshape.learn(components=4, iterations=5, rounds=1,
                                       max_points=300) == {'FINISHED'}
        assert bpy.ops.handshape.random_shape(seed=4) == {'FINISHED'}
        hand = bpy.data.objects[props.hand_object]
        subject = sorted((c for c in bpy.data.collections if c.get("handshape_subject_dir")),
                         key=lambda c: c.name)[0]
        for o in bpy.context.view_layer.objects:
            o.select_set(o.name in subject.objects and o.get("handshape_scan") is not None)
        assert bpy.ops.handshape.fit(iterations=5, max_points=300) == {'FINISHED'}
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        hand.select_set(True)
        bpy.context.view_layer.objects.active = hand
    win, area, ui, main = xvfb_ui.main_view3d()
    space = area.spaces[0]
    space.shading.type = 'SOLID'
    space.overlay.show_floor = False
    space.overlay.show_axis_x = space.overlay.show_axis_y = False
    space.show_object_viewport_camera = False  # the scans' cameras' frustum lines
    yield from xvfb_ui.show_handshape_tab()
    # widen the sidebar: drag its left edge (the region's scale zone) to the left
    width0 = ui.width
    for edge in (2, 0, 4, -2, 6):
        win, area, ui, main = xvfb_ui.main_view3d()
        x, y = ui.x + edge, ui.y + ui.height // 2
        xvfb_ui.mouse_move(win, x, y)
        yield 0.1
        xvfb_ui.xdo("mousedown", 1)
        yield 0.1
        for dx in range(20, 141, 20):
            xvfb_ui.mouse_move(win, x - dx, y)
            yield 0.05
        xvfb_ui.xdo("mouseup", 1)
        yield 0.3
        win, area, ui, main = xvfb_ui.main_view3d()
        if ui.width > width0 + 50:
            break
    print("panel_screenshot: sidebar %d px wide (was %d)" % (ui.width, width0))
    # look at the back of the hand, framed in the part of the view the sidebar leaves
    with xvfb_ui.override():
        bpy.ops.view3d.view_axis(type='TOP')
        bpy.ops.view3d.view_selected()
    xvfb_ui.mouse_move(win, main.x + 10, main.y + 10)
    yield from settle()
    with xvfb_ui.override(area=area):
        bpy.ops.screen.screenshot_area(filepath=out)
    if not os.path.isfile(out):
        raise RuntimeError("no screenshot written")
    print("panel_screenshot: wrote %s" % out)


def settle(quiet=1.5, limit_s=60):
    """Wait until the viewport has stopped redrawing (its anti-aliasing passes)."""
    t0 = last = calm = time.perf_counter()
    while True:
        yield 0.02
        now = time.perf_counter()
        if now - last > 0.04:
            calm = now
        last = now
        if now - calm >= quiet or now - t0 > limit_s:
            return


argv = sys.argv[sys.argv.index("--") + 1:]
if len(argv) != 2:
    print(__doc__)
    sys.exit(2)
run_blender_tests.install(argv[0])
bpy.context.preferences.view.show_splash = False
xvfb_ui.run_steps(lambda: steps(os.path.abspath(argv[1])))
