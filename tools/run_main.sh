#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs what is missing, builds,
# and runs the pipeline on the shipped defaults. Outputs go to out/ (or $1).
# Today: the standard template hand, written as a mesh with its joints and
# rendered to a picture. Later stages (synthesize scans -> learn -> fit ->
# export .glb) are added here as they land.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
out="$(realpath -m "${1:-$here/out}")"
cd "$here"
tools/install_deps.sh all
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"${HS_JOBS:-2}" --target handshape_cli >/dev/null
mkdir -p "$out"
hs=build/handshape

echo "== template"
$hs template --out "$out/template.obj" --joints "$out/template_joints.txt"

echo "== picture"
blender -b --factory-startup --python-exit-code 1 --python tools/render_mesh.py -- \
  "$out/template.obj" "$out/template.png" --joints "$out/template_joints.txt" >"$out/render.log" 2>&1 \
  || { echo "rendering failed, see $out/render.log"; exit 1; }
echo "  wrote $out/template.png"
echo "done: outputs in $out"
