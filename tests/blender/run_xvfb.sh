#!/bin/sh
# The add-on in the real Blender UI under Xvfb: the threaded (modal) learn path,
# the UI timer latency while it runs, Esc cancelling (tests/blender/modal_learn_xvfb.py).
#   tests/blender/run_xvfb.sh            (about 30 s)
# Uses a temporary Blender user folder so your own preferences stay untouched.
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BLENDER=${BLENDER:-blender}
ZIP=$("$ROOT/tools/build_addon.sh" ${HS_BUILD:-} | tail -n 1)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export BLENDER_USER_SCRIPTS="$TMP/scripts" BLENDER_USER_CONFIG="$TMP/config"
mkdir -p "$BLENDER_USER_SCRIPTS/addons" "$BLENDER_USER_CONFIG"
xvfb-run -a -s "-screen 0 1280x800x24" "$BLENDER" --factory-startup --python-exit-code 1 \
    --python "$ROOT/tests/blender/modal_learn_xvfb.py" -- "$ZIP" \
    >"$TMP/log" 2>&1 || { cat "$TMP/log"; echo "run_xvfb.sh: FAILED" >&2; exit 1; }
grep -E "^(IDLE|REDRAW|LEARNING|STALLS|TARGET|CANCEL|MODAL OK)" "$TMP/log"
