#!/bin/sh
# Build the add-on zip and run the Blender tests in headless Blender:
#   tests/blender/run.sh [pytest args...]
# Uses a temporary Blender user folder so your own preferences stay untouched.
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BLENDER=${BLENDER:-blender}
ZIP=$("$ROOT/tools/build_addon.sh" ${HS_BUILD:-} | tail -n 1)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export BLENDER_USER_SCRIPTS="$TMP/scripts" BLENDER_USER_CONFIG="$TMP/config"
mkdir -p "$BLENDER_USER_SCRIPTS/addons" "$BLENDER_USER_CONFIG"
"$BLENDER" -b --factory-startup --python-exit-code 1 \
    --python "$ROOT/tests/blender/run_blender_tests.py" -- "$ZIP" "$@"
