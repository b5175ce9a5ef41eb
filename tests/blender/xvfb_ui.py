"""Helpers for scripts that drive the real Blender UI under Xvfb
(tests/blender/modal_learn_xvfb.py, tools/panel_screenshot.py).

A script is a generator of waits: `run_steps(steps)` registers a
bpy.app.timers callback that resumes the generator, waits the number of
seconds it yields, and exits Blender with 0 when it returns, 1 on an exception
(os._exit: Blender's own exit would wait for the UI).

Blender 3.4 cannot switch the sidebar's tab from Python (no
Region.active_panel_category), so `show_handshape_tab` scrolls the mouse wheel
over the sidebar's tab strip with Window.event_simulate, as a user would: Blender
must run with --enable-event-simulate (which also makes it ignore real input).
Whether the tab is showing is told by a draw function appended to the
Handshape panel: Blender calls it only when it draws the panel.
"""

import os
import sys
import time
import traceback

import bpy


def fail(msg):
    print("XVFB SCRIPT FAILED: " + msg)
    sys.stdout.flush()
    os._exit(1)


def run_steps(steps, first_interval=1.0):
    gen = steps()

    def tick():
        try:
            return next(gen)
        except StopIteration:
            sys.stdout.flush()
            os._exit(0)
        except BaseException:
            traceback.print_exc()
            fail("exception in the script")

    bpy.app.timers.register(tick, first_interval=first_interval)


def main_view3d():
    """(window, the largest 3D viewport area, its sidebar region, its main region)."""
    win = bpy.context.window_manager.windows[0]
    areas = [a for a in win.screen.areas if a.type == 'VIEW_3D']
    if not areas:
        raise RuntimeError("no 3D viewport in the window")
    area = max(areas, key=lambda a: a.width * a.height)
    ui = [r for r in area.regions if r.type == 'UI'][0]
    main = [r for r in area.regions if r.type == 'WINDOW'][0]
    return win, area, ui, main


def override(area=None, region=None):
    """A context override for operators that need a window / 3D viewport."""
    win, a, _ui, main = main_view3d()
    area = area or a
    return bpy.context.temp_override(window=win, screen=win.screen, area=area,
                                     region=region or main)


def show_handshape_tab(max_steps=24):
    """Generator: open the sidebar of the main 3D viewport and bring its
    "Handshape" tab to the front. Raises RuntimeError if that fails."""
    if "--enable-event-simulate" not in sys.argv:
        raise RuntimeError("run Blender with --enable-event-simulate")
    from handshape import panels
    seen = []

    def hook(self, context):
        seen.append(time.perf_counter())

    panels.HANDSHAPE_PT_main.append(hook)
    try:
        win, area, ui, _main = main_view3d()
        area.spaces[0].show_region_ui = True
        yield 0.5
        for step in range(max_steps):
            del seen[:]
            ui.tag_redraw()
            yield 0.3
            if seen:
                return
            win, area, ui, _main = main_view3d()
            # the tab strip runs along the sidebar's right edge; the wheel over it
            # moves to the next (down) / previous (up) tab
            x, y = ui.x + ui.width - 8, ui.y + ui.height // 2
            win.event_simulate('MOUSEMOVE', 'NOTHING', x=x, y=y)
            win.event_simulate('WHEELDOWNMOUSE' if step < max_steps // 3 else 'WHEELUPMOUSE',
                               'PRESS', x=x, y=y)
        raise RuntimeError("the Handshape tab did not come to the front")
    finally:
        panels.HANDSHAPE_PT_main.remove(hook)
