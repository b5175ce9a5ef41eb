#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs what is missing, builds,
# then runs the whole pipeline on the shipped default recipe (samples/README.md):
#   synthesize scans -> learn a model -> fit an unseen subject from 2 frames
#   -> export a rigged .glb -> render pictures.
# Outputs go to out/ (or $1). Sizes can be changed with HS_SUBJECTS,
# HS_FRAMES, HS_POINTS, HS_COMPONENTS.
set -euo pipefail
# One block, read whole before it runs (as run_experiments.sh): an edit to
# this file during a run cannot shift what bash reads next.
{
here="$(cd "$(dirname "$0")/.." && pwd)"
out="$(realpath -m "${1:-$here/out}")"
cd "$here"
S="${HS_SUBJECTS:-10}" F="${HS_FRAMES:-3}" N="${HS_POINTS:-500}" K="${HS_COMPONENTS:-4}"
tools/install_deps.sh all
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"${HS_JOBS:-2}" --target handshape_cli >/dev/null
mkdir -p "$out"
hs=build/handshape
t0=$(date +%s)

echo "== 1. template"
$hs template --out "$out/template.obj" --joints "$out/template_joints.txt"

echo "== 2. synthetic scans (seed 1): $S training subjects x $F frames, 1 unseen subject x 2 frames"
rm -rf "$out/data" && mkdir -p "$out/data"
$hs synth "$out/data/train" --subjects "$S" --frames "$F" --seed 1
$hs synth "$out/data/test" --subjects 1 --frames 2 --seed 1 --first-subject 1000

echo "== 3. learn (joint fit, K = $K, $N points per frame)"
$hs learn "$out/data/train" --components "$K" --points "$N" --out "$out/model.hsm"
$hs info "$out/model.hsm"

echo "== 4. fit the unseen subject from 2 frames and export the personalized hand"
test_frames=("$out"/data/test/subject_*/frame_00.json "$out"/data/test/subject_*/frame_01.json)
$hs fit "$out/model.hsm" "${test_frames[@]}" --points "$N" --out "$out/hand.glb" \
  --report "$out/fit.json" --meshes "$out/fit_mesh" --animation
$hs export "$out/model.hsm" --model-modes --out "$out/model_modes.glb"

echo "== 5. pictures"
render() { # mesh-or-glb out.png [args]
  local in="$1" png="$2"; shift 2
  blender -b --factory-startup --python-exit-code 1 --python "$@" >"$out/render.log" 2>&1 \
    || { echo "rendering $png failed, see $out/render.log"; exit 1; }
  echo "  wrote $png"
}
render "$out/template.obj" "$out/template.png" tools/render_mesh.py -- "$out/template.obj" "$out/template.png" \
  --joints "$out/template_joints.txt"
render "$out/hand.glb" "$out/hand.png" tests/gltf/render_glb.py -- "$out/hand.glb" "$out/hand.png"

echo "done in $(( $(date +%s) - t0 )) s: outputs in $out"
echo "  model.hsm        the learned model ($K components)"
echo "  hand.glb         the unseen subject's personalized rigged hand (glTF, with a preview animation)"
echo "  fit.json         its shape, poses and residuals; fit_mesh_*.ply the fitted surfaces per frame"
echo "  model_modes.glb  the model for inspection: each shape mode as morph targets"
echo "  *.png            pictures of the template and the exported hand"
exit
}
