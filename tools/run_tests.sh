#!/usr/bin/env bash
# All of handshape's tests, from a fresh Debian 12 machine:
# installs what is missing, builds a normal and an ASan+UBSan build (warnings
# are errors), and runs every test in both.
set -euo pipefail
# One block, read whole before it runs (as run_experiments.sh): an edit to
# this file during a run cannot shift what bash reads next.
{
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
jobs="${HS_JOBS:-2}"

tools/install_deps.sh all

run_build() { # dir, extra cmake args...
  local dir="$1"; shift
  cmake -S . -B "$dir" -DHS_WERROR=ON "$@" >/dev/null
  cmake --build "$dir" -j"$jobs" >/dev/null
}

echo "== release build"
run_build build -DCMAKE_BUILD_TYPE=Release
(cd build && ctest --output-on-failure -j"$jobs")
n_release=$(cd build && ctest -N | sed -n 's/^Total Tests: //p')

echo "== sanitized build (AddressSanitizer + UndefinedBehaviorSanitizer)"
run_build build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHS_SANITIZE=ON
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
(cd build-asan && ctest --output-on-failure -j"$jobs")
n_asan=$(cd build-asan && ctest -N | sed -n 's/^Total Tests: //p')

echo "== glTF export: Khronos validator and Blender's importer on exported files"
tests/gltf/run.sh build
n_gltf=1

echo "== the Blender add-on: pytest inside the real headless Blender"
HS_BUILD="$here/build" tests/blender/run.sh -q
n_blender=1

echo "== the Blender add-on in the real UI under Xvfb: modal learn, UI latency, Esc"
HS_BUILD="$here/build" tests/blender/run_xvfb.sh
n_xvfb=1

echo "== fuzz targets, briefly (tools/run_fuzz.sh SECONDS runs them longer)"
tools/run_fuzz.sh "${HS_FUZZ_SECONDS:-15}"

# Reached only if everything above passed (set -e): one closing line.
echo "summary: $((n_release + n_asan + n_gltf + n_blender + n_xvfb + 3)) passed, 0 failed (release ${n_release}, sanitized ${n_asan}, glTF end-to-end ${n_gltf}, Blender add-on suite ${n_blender}, Blender UI under Xvfb ${n_xvfb}, fuzz targets 3)"
exit
}
