#!/bin/sh
# Build the add-on zip and run the Blender tests in headless Blender:
#   tests/blender/run.sh [pytest args...]
# A temporary Blender user folder keeps your own preferences untouched (blender_env.sh).
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
. "$ROOT/tests/blender/blender_env.sh"
"$BLENDER" -b --factory-startup --python-exit-code 1 \
    --python "$ROOT/tests/blender/run_blender_tests.py" -- "$ZIP" "$@"
