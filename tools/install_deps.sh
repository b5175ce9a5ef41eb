#!/usr/bin/env bash
# Installs the Debian packages handshape needs, if any is missing.
# Usage: tools/install_deps.sh [build|test|all|experiments]   (default: all)
#   build: compilers and the libraries the C library links
#   test:  + Blender, Python test tools, clang for fuzzing, Xvfb, glTF validator (npm)
set -euo pipefail
what="${1:-all}"

build_pkgs=(cmake make gcc g++ pkg-config
  libosd-dev       # OpenSubdiv: Loop limit surface evaluation
  libceres-dev     # Ceres Solver: the learning and fitting optimizer (brings Eigen, SuiteSparse)
  libeigen3-dev    # Eigen: small dense linear algebra in the C++ adapters
  libtinygltf-dev  # tinygltf: writing glTF 2.0 / .glb
  libpng-dev       # libpng: 16-bit depth PNG loading
  libjansson-dev   # jansson: JSON sidecars and reports
  libnanoflann-dev # nanoflann: k-d tree for closest-point queries
)
test_pkgs=(clang libclang-rt-14-dev  # libFuzzer and sanitizers for fuzz targets
  blender python3-numpy python3-pytest  # the add-on's tests run in the real Blender
  xvfb xauth xdotool imagemagick)    # the UI under Xvfb (xvfb-run needs xauth; input via xdotool), picture checks

pkgs=("${build_pkgs[@]}")
if [ "$what" = experiments ]; then pkgs+=(python3-matplotlib)   # plots of the experiment report
elif [ "$what" != build ]; then pkgs+=("${test_pkgs[@]}"); fi

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "install_deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ "$what" != build ] && [ "$what" != experiments ]; then
  # Node.js + npm for the Khronos glTF validator; some images ship Node from
  # elsewhere, whose npm conflicts with Debian's: use what is there.
  if ! command -v npm >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
  fi
  here="$(cd "$(dirname "$0")/.." && pwd)"
  if [ ! -f "$here/tools/node_modules/gltf-validator/package.json" ]; then
    (cd "$here/tools" && npm ci --silent --no-audit --no-fund >/dev/null)
  fi
fi
echo "install_deps: all dependencies present"
