#!/bin/sh
# run.sh — end-to-end test of the glTF export: export files with the CLI
# into a temporary folder, validate each with the Khronos glTF validator
# (0 errors, 0 warnings) and import each in headless Blender (a working rig).
#   tests/gltf/run.sh [BUILD_DIR]      (default: $HS_BUILD or ./build)
# Exits non-zero on any failure.
set -u
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${1:-${HS_BUILD:-$ROOT/build}}
CLI=$BUILD/handshape
TEST=$BUILD/test_export
[ -x "$CLI" ] || { echo "no CLI at $CLI (build first)"; exit 1; }
[ -x "$TEST" ] || { echo "no test_export at $TEST (build first)"; exit 1; }
OUT=$(mktemp -d /tmp/hs_gltf_run.XXXXXX)
trap 'rm -rf "$OUT"' EXIT
fail=0
step() { echo "== $*"; }
run() { "$@" || { echo "FAILED: $*"; fail=1; }; }

step "a K = 3 test model"
run "$TEST" --write-model "$OUT/k3.hsm"

step "exports"
run "$CLI" export --template --out "$OUT/template_l0.glb" --level 0
run "$CLI" export --template --out "$OUT/template_l1.gltf" --level 1
run "$CLI" export --template --out "$OUT/template_l2_anim.glb" --animation
run "$CLI" export "$OUT/k3.hsm" --out "$OUT/k3_l2_morphs.glb" --beta 1,0.8,-1.5 --morphs
run "$CLI" export "$OUT/k3.hsm" --out "$OUT/k3_l2_all.gltf" --beta 1,-0.5,1 --morphs --animation
run "$CLI" export "$OUT/k3.hsm" --out "$OUT/k3_modes.glb" --model-modes
run "$CLI" export "$OUT/k3.hsm" --out "$OUT/k3_modes_l1.gltf" --model-modes --level 1
# bad arguments must fail
for bad in "--template --out $OUT/x.obj" "--template --out $OUT/x.glb --level 5" \
           "$OUT/k3.hsm --out $OUT/x.glb --beta 1,2" "--template --out $OUT/no/such/x.glb"; do
  # shellcheck disable=SC2086
  if "$CLI" export $bad 2>/dev/null; then echo "FAILED: 'export $bad' succeeded"; fail=1; fi
done

step "Khronos glTF validator"
run node "$ROOT/tests/gltf/validate.js" "$OUT"/*.glb "$OUT"/*.gltf

step "Blender import"
B="blender -b --factory-startup --python-exit-code 1 --python $ROOT/tests/gltf/blender_import_test.py --"
M="mode_2_+3sigma,mode_2_-3sigma,mode_3_+3sigma,mode_3_-3sigma"
blend() {
  log="$OUT/blender.log"
  if $B "$@" > "$log" 2>&1; then grep -E "^(ok|  )" "$log" | grep -v "^  if not" ; else cat "$log"; echo "FAILED: blender $*"; fail=1; fi
}
blend "$OUT/template_l0.glb" "$OUT/template_l1.gltf" --targets ""
blend "$OUT/template_l2_anim.glb" --animation --targets ""
blend "$OUT/k3_l2_morphs.glb" "$OUT/k3_modes.glb" "$OUT/k3_modes_l1.gltf" --targets "$M"
blend "$OUT/k3_l2_all.gltf" --animation --targets "$M"

if [ "$fail" -ne 0 ]; then echo "run.sh: FAILED"; exit 1; fi
echo "run.sh: all passed"
