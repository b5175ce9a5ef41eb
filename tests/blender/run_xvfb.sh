#!/bin/sh
# The add-on in the real Blender UI under Xvfb: the threaded (modal) learn path,
# the UI timer latency while it runs, Esc cancelling (tests/blender/modal_learn_xvfb.py).
#   tests/blender/run_xvfb.sh            (about 30 s)
# A temporary Blender user folder keeps your own preferences untouched (blender_env.sh).
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
. "$ROOT/tests/blender/blender_env.sh"
xvfb-run -a -s "-screen 0 1280x800x24" "$BLENDER" --factory-startup --python-exit-code 1 \
    --python "$ROOT/tests/blender/modal_learn_xvfb.py" -- "$ZIP" \
    >"$TMP/log" 2>&1 || { cat "$TMP/log"; echo "run_xvfb.sh: FAILED" >&2; exit 1; }
grep -E "^(IDLE|REDRAW|LEARNING|STALLS|TARGET|CANCEL|MODAL OK)" "$TMP/log"
