#!/bin/sh
# Build libhandshape (if needed) and zip the Blender add-on with the library inside:
#   tools/build_addon.sh [BUILD_DIR]     -> build/handshape_addon.zip
# BUILD_DIR defaults to build-addon (a CMake Release build of this tree).
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build-addon}
OUT=$ROOT/build/handshape_addon.zip
JOBS=${JOBS:-2}

if [ ! -f "$BUILD/CMakeCache.txt" ]; then
    cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$BUILD" -j"$JOBS" --target handshape
LIB="$BUILD/libhandshape.so"
[ -f "$LIB" ] || { echo "build_addon.sh: $LIB was not built" >&2; exit 1; }

# The single .so needs only system libraries (Ceres, OpenSubdiv, ... from Debian):
# fail early if one is missing.
if command -v ldd >/dev/null 2>&1 && ldd "$LIB" | grep -q "not found"; then
    echo "build_addon.sh: unresolved dependencies of $LIB:" >&2
    ldd "$LIB" | grep "not found" >&2
    exit 1
fi

STAGE=$(mktemp -d)
trap 'rm -rf "$STAGE"' EXIT
mkdir -p "$STAGE/handshape" "$ROOT/build"
for f in "$ROOT"/blender_addon/handshape/*.py; do cp "$f" "$STAGE/handshape/"; done
cp -L "$LIB" "$STAGE/handshape/libhandshape.so"
rm -f "$OUT"
(cd "$STAGE" && python3 - "$OUT" <<'PY'
import os, sys, zipfile
out = sys.argv[1]
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for root, _dirs, files in os.walk("handshape"):
        for f in sorted(files):
            p = os.path.join(root, f)
            z.write(p, p)
PY
)
echo "$OUT"
