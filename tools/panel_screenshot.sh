#!/bin/sh
# Screenshot of the add-on's sidebar panel ("Handshape" tab of the 3D viewport's
# N panel) in the real Blender UI under Xvfb, with a model learned, shaped and
# fitted through the panel's operators (tools/panel_screenshot.py):
#   tools/panel_screenshot.sh [OUT.png]        (default samples/panel.png; ~30 s)
# A temporary Blender user folder keeps your own preferences untouched (blender_env.sh).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=$(realpath -m "${1:-$ROOT/samples/panel.png}")
. "$ROOT/tests/blender/blender_env.sh"
xvfb-run -a -s "-screen 0 1440x1100x24" "$BLENDER" --factory-startup --python-exit-code 1 \
    --python "$ROOT/tools/panel_screenshot.py" -- "$ZIP" "$OUT" \
    >"$TMP/log" 2>&1 || { cat "$TMP/log"; echo "panel_screenshot.sh: FAILED" >&2; exit 1; }
grep "^panel_screenshot:" "$TMP/log"
