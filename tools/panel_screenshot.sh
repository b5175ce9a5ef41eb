#!/bin/sh
# Screenshot of the add-on's sidebar panel ("Handshape" tab of the 3D viewport's
# N panel) in the real Blender UI under Xvfb, with a model learned, shaped and
# fitted through the panel's operators (tools/panel_screenshot.py):
#   tools/panel_screenshot.sh [OUT.png]        (default samples/panel.png; ~30 s)
# Uses a temporary Blender user folder so your own preferences stay untouched.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=$(realpath -m "${1:-$ROOT/samples/panel.png}")
BLENDER=${BLENDER:-blender}
ZIP=$("$ROOT/tools/build_addon.sh" ${HS_BUILD:-} | tail -n 1)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export BLENDER_USER_SCRIPTS="$TMP/scripts" BLENDER_USER_CONFIG="$TMP/config"
mkdir -p "$BLENDER_USER_SCRIPTS/addons" "$BLENDER_USER_CONFIG"
xvfb-run -a -s "-screen 0 1440x1100x24" "$BLENDER" --factory-startup --python-exit-code 1 \
    --python "$ROOT/tools/panel_screenshot.py" -- "$ZIP" "$OUT" \
    >"$TMP/log" 2>&1 || { cat "$TMP/log"; echo "panel_screenshot.sh: FAILED" >&2; exit 1; }
grep "^panel_screenshot:" "$TMP/log"
