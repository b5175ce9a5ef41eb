"""Exercise the modal (threaded) learn path in a real UI Blender under Xvfb:

    xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup --python-exit-code 1 \
        --python tests/blender/modal_learn_xvfb.py -- build/handshape_addon.zip

Installs the add-on (like run_blender_tests.py), makes a tiny dataset, invokes
handshape.learn with INVOKE_DEFAULT (worker thread + modal timer), measures the
UI timer latency while learning runs (how late bpy.app.timers fire: the UI
stays responsive only if the GIL is released), checks a model was built, quits
with exit code 0 on success and 1 on failure.
"""

import os
import sys
import tempfile
import time
import traceback

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_blender_tests  # noqa: E402  (install helper; its main() does not run on import)

state = {"t0": None, "lat": [], "last": None, "phase": "start"}


def fail(msg):
    print("MODAL TEST FAILED: " + msg)
    sys.stdout.flush()
    os._exit(1)


def tick():
    try:
        now = time.perf_counter()
        if state["last"] is not None:
            state["lat"].append(now - state["last"] - 0.02)
        state["last"] = now
        props = bpy.context.scene.handshape
        if state["phase"] == "start":
            state.update(phase="idle", idle_t0=now, lat=[])
        elif state["phase"] == "idle":
            if now - state["idle_t0"] < 3.0:
                return 0.02
            lat = sorted(state["lat"])
            state["idle"] = (len(lat), 1e3 * lat[len(lat) // 2], 1e3 * lat[-1])
            print("IDLE: %d ticks in 3 s, timer latency median %.1f ms, max %.1f ms" % state["idle"])
            from handshape import binding
            d = tempfile.mkdtemp()
            binding.synth_dataset(d + "/ds", subjects=3, frames_per_subject=2, clean=True)
            bpy.ops.handshape.import_dataset(directory=d + "/ds", max_points=300)
            win = bpy.context.window_manager.windows[0]
            area = [a for a in win.screen.areas if a.type == 'VIEW_3D'][0]
            with bpy.context.temp_override(window=win, screen=win.screen, area=area):
                r = bpy.ops.handshape.learn('INVOKE_DEFAULT', components=3, iterations=8,
                                            rounds=2, max_points=300, threads=int(os.environ.get("HS_THREADS", "2")),
                                            filepath=d + "/modal.hsm")
            state["invoke_dt"] = time.perf_counter() - now
            if r != {'RUNNING_MODAL'}:
                fail("learn invoke returned %s" % r)
            state.update(phase="running", t0=now, lat=[], out=d + "/modal.hsm")
        elif state["phase"] == "running":
            if not props.learn_running:
                dt = now - state["t0"]
                lat = sorted(state["lat"])
                if not os.path.isfile(state["out"]) or not props.learn_status.startswith("Done"):
                    fail("no model: status %r" % props.learn_status)
                hand = bpy.data.objects.get(props.hand_object)
                if hand is None:
                    fail("no hand object")
                print("MODAL OK: learned in %.2f s; %d timer ticks; timer latency median %.1f ms, "
                      "max %.1f ms; invoke returned after %.2f s (dataset made + imported in it); status %r" % (dt, len(lat), 1e3 * lat[len(lat) // 2],
                                                  1e3 * lat[-1], state['invoke_dt'], props.learn_status))
                sys.stdout.flush()
                os._exit(0)
            if now - state["t0"] > 120:
                fail("timeout; status %r" % props.learn_status)
        return 0.02
    except Exception:
        traceback.print_exc()
        fail("exception")


argv = sys.argv[sys.argv.index("--") + 1:]
run_blender_tests.install(argv[0])
bpy.app.timers.register(tick, first_interval=1.0)
