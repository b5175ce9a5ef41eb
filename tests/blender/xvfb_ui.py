"""Helpers for scripts that drive the real Blender UI under Xvfb
(tests/blender/modal_learn_xvfb.py, tools/panel_screenshot.py).

A script is a generator of waits: `run_steps(steps)` registers a
bpy.app.timers callback that resumes the generator, waits the number of
seconds it yields, and exits Blender with 0 when it returns, 1 on an exception
(os._exit: Blender's own exit would wait for the UI).

Input goes in as a user's would: real X events from xdotool (XTEST) at the
pointer's position; Blender 3.4 cannot switch the sidebar's tab from Python (no
Region.active_panel_category), so `show_handshape_tab` turns the mouse wheel over
the sidebar's tab strip. Whether the tab is showing is told by a draw function
appended to the Handshape panel: Blender calls it only when it draws the panel.
(Window.event_simulate would need --enable-event-simulate, with which Blender's
main loop never sleeps: a core at 100 %, which distorts any timing.)
"""

import os
import subprocess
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


def xdo(*args):
    """Run xdotool (X events through XTEST, on $DISPLAY)."""
    subprocess.run(["xdotool"] + [str(a) for a in args], check=True, timeout=20,
                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _window_origin(win):
    """Top-left corner of Blender's X window on the screen."""
    out = subprocess.run(["xdotool", "search", "--class", "blender"], check=True, timeout=20,
                         stdout=subprocess.PIPE, text=True).stdout.split()
    best = None
    for wid in out:
        geo = subprocess.run(["xdotool", "getwindowgeometry", "--shell", wid], timeout=20,
                             stdout=subprocess.PIPE, text=True).stdout
        g = dict(line.split("=", 1) for line in geo.split() if "=" in line)
        if int(g.get("WIDTH", 0)) == win.width and int(g.get("HEIGHT", 0)) == win.height:
            best = (int(g["X"]), int(g["Y"]))
    if best is None:
        raise RuntimeError("Blender's X window was not found")
    return best


def screen_xy(win, x, y):
    """Blender window coordinates (origin bottom left) -> X screen coordinates."""
    ox, oy = _window_origin(win)
    return ox + int(x), oy + win.height - int(y)


def mouse_move(win, x, y):
    xdo("mousemove", *screen_xy(win, x, y))


def wheel(win, x, y, down=True):
    xdo("mousemove", *screen_xy(win, x, y))
    xdo("click", 5 if down else 4)


def key(win, x, y, name):
    """Press and release a key with the pointer at (x, y) (Xvfb has no window
    manager: the keyboard goes to the window under the pointer)."""
    xdo("mousemove", *screen_xy(win, x, y))
    xdo("key", name)


def show_handshape_tab(max_steps=24):
    """Generator: open the sidebar of the main 3D viewport and bring its
    "Handshape" tab to the front. Raises RuntimeError if that fails."""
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
            wheel(win, ui.x + ui.width - 8, ui.y + ui.height // 2, down=step < max_steps // 3)
        raise RuntimeError("the Handshape tab did not come to the front")
    finally:
        panels.HANDSHAPE_PT_main.remove(hook)
