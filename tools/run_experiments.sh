#!/usr/bin/env bash
# The paper's experiments on synthetic data, in one command: learning with the
# joint fit, the PCA baseline and the template baseline, then personalizing
# held-out subjects; writes results/report.md (+ PNG plots) from the runs.
#   tools/run_experiments.sh [RESULTS_DIR]        (default: results/)
# Size: HS_EXP_SUBJECTS (10), HS_EXP_FRAMES (3), HS_EXP_POINTS (500),
# HS_EXP_KS ("1 2 4 6 8 10": the error-vs-K sweep), HS_EXP_K (4: the K of
# the frames and noise runs), HS_EXP_TEST_SUBJECTS (4: held-out subjects, from
# 1000). Subjects and poses for testing are kept apart from those for learning. About 14 minutes on 2 cores
# with the defaults (session 20, from no data; 31 at the standard size with its data synthesized); the issue's standard problem is HS_EXP_SUBJECTS=20
# HS_EXP_FRAMES=5 HS_EXP_POINTS=1000 HS_EXP_KS=6 HS_EXP_K=6.
set -euo pipefail
# The whole script is one block, read before it runs: bash reads a script as
# it goes, so an edit to this file during a run of half an hour would
# otherwise run the rest from a shifted offset.
{
here="$(cd "$(dirname "$0")/.." && pwd)"
out="$(realpath -m "${1:-$here/results}")"
cd "$here"
tools/install_deps.sh experiments
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"${HS_JOBS:-2}" --target bench_learn >/dev/null
TS="${HS_EXP_TEST_SUBJECTS:-4}"
S="${HS_EXP_SUBJECTS:-10}" F="${HS_EXP_FRAMES:-3}" N="${HS_EXP_POINTS:-500}" KS="${HS_EXP_KS:-1 2 4 6 8 10}"
mkdir -p "$out/raw"
data="$out/data"
run() { # name, args...
  local name="$1"; shift
  echo "== $name"
  build/bench_learn --data "$data" --subjects "$S" --frames "$F" --points "$N" --test-subjects "$TS" "$@" \
    > "$out/raw/$name.log" 2> "$out/raw/$name.err"
  grep -E "^(LEARN|RESULT|TRAIN)" "$out/raw/$name.log" | sed 's/^/   /'
}
# Models learned here are kept in $out/models_K* for the runs that test the
# same models another way (learning is deterministic: the same data and
# options give the same model); models left by an earlier invocation, maybe
# of other code, are not reused.
rm -rf "$out"/models_K* "$out"/models_complete_K*
for K in $KS; do
  run "partial_K$K" --components "$K" --test-frames 2 --models "$out/models_K$K"
  run "complete_K$K" --components "$K" --test-frames 2 --clean --full --models "$out/models_complete_K$K"
done
K4="${HS_EXP_K:-4}"
for T in 1 5; do run "partial_K${K4}_frames$T" --components "$K4" --test-frames "$T" --models "$out/models_K${K4}"; done
run "partial_K${K4}_noise2" --components "$K4" --test-frames 2 --noise 2
run "partial_K${K4}_kpnoise20" --components "$K4" --test-frames 2 --keypoint-noise 0.02
# a tracker that loses fingers: 20 % of the keypoints 30-60 mm off, in learning and test data
run "partial_K${K4}_kpoutliers20" --components "$K4" --test-frames 2 --keypoint-outliers 20
# what bounds the comparison: each test subject's own shape, the PCA span
# with its best beta, and the PCA and joint models learned from the test
# subjects' own complete, clean frames, fitted like the learned models
# (bench_learn --oracle)
run "partial_K${K4}_oracle" --components "$K4" --test-frames 2 --method pca --models "$out/models_K${K4}" --oracle
# the joint model's span with each subject's best beta, likewise
run "partial_K${K4}_oracle_joint" --components "$K4" --test-frames 2 --method template --models "$out/models_K${K4}" \
  --oracle-span --oracle-ref joint
# the learners given their training subjects whole and clean: the complete
# runs' models fitted to the partial, noisy test frames (what learning from
# partial, noisy scans costs), and a PCA of as many other subjects' own
# shapes (bench_learn --oracle-population)
run "complete_K${K4}_on_partial" --components "$K4" --test-frames 2 --models "$out/models_complete_K${K4}"
run "partial_K${K4}_population" --components "$K4" --test-frames 2 --method template --models "$out/models_K${K4}" \
  --oracle-population "$S"
# Debian's python3 has the matplotlib the install step brings (a pyenv python may not)
py=python3; [ -x /usr/bin/python3 ] && py=/usr/bin/python3
"$py" tools/experiments_report.py "$out"
echo "report: $out/report.md"
exit
}
