#!/usr/bin/env bash
# Builds the scan fuzz targets with clang (libFuzzer + ASan + UBSan) into
# build-fuzz/ and runs each for the given seconds (default 20) on a copy of
# its corpus (tests/fuzz/corpus/<name>/ is only read). Exits non-zero if a
# target crashes, leaks or trips a sanitizer; the reproducer is left in
# build-fuzz/ (crash-*, leak-*, ...).
#   tools/run_fuzz.sh [seconds]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
secs="${1:-20}"
out="$here/build-fuzz"
mkdir -p "$out"
CC="${CC:-clang}"
jinc="$(pkg-config --cflags jansson 2>/dev/null || true)"
pnginc="$(pkg-config --cflags libpng 2>/dev/null || true)"
flags=(-std=c11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -I"$here/core/include" -I"$here/core/src" $jinc $pnginc)
# the loaders under test and what they use (no C++ dependency)
srcs=("$here/core/src/scan.c" "$here/core/src/scan_json.c" "$here/core/src/scan_png.c"
      "$here/core/src/scan_ply.c" "$here/core/src/preprocess.c" "$here/core/src/error.c"
      "$here/core/src/alloc.c" "$here/core/src/skeleton.c"
      "$here/core/src/model_file.c" "$here/core/src/model.c" "$here/core/src/pose.c" # + the .hsm loader
      "$here/core/src/atomic_file.c" "$here/core/src/linalg.c" "$here/core/src/scratch.c"
      "$here/core/src/template_shape.c") # the template skeleton (pose-only segmentation)
libs=(-lpng -ljansson -lm)
status=0
for t in scan_json_png:png_json ply:ply hsm:hsm; do
  name="${t%%:*}"; corpus="${t##*:}"
  maxlen=65536; [ "$name" = hsm ] && maxlen=131072 # the template seed is 104 KB
  echo "== fuzz_$name: build"
  "$CC" "${flags[@]}" "$here/tests/fuzz/fuzz_$name.c" "${srcs[@]}" "${libs[@]}" -o "$out/fuzz_$name"
  work="$out/corpus_$corpus"
  mkdir -p "$work"
  cp -n "$here/tests/fuzz/corpus/$corpus/"* "$work/" 2>/dev/null || true
  echo "== fuzz_$name: ${secs}s"
  if ! (cd "$out" && ASAN_OPTIONS=detect_leaks=1 "./fuzz_$name" -max_total_time="$secs" \
          -max_len="$maxlen" -timeout=10 -rss_limit_mb=2048 "$work" > "$out/fuzz_$name.log" 2>&1); then
    echo "fuzz_$name FAILED; see $out/fuzz_$name.log"; tail -30 "$out/fuzz_$name.log"; status=1
  else
    grep -E "^#[0-9]+.*(DONE|pulse)" "$out/fuzz_$name.log" | tail -1 || true
  fi
done
exit $status
