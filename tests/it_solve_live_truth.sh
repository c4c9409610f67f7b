#!/bin/bash
# it_solve_live_truth.sh - the live solve against a known truth (issue 13:
# the live solve within 0.3 cm of the whole take's). solve_truth makes
# Kinect-like takes of its procedural motion seen from 90 degrees (noise
# and bone-length variation measured on the vendored Ges01 capture,
# self-occlusion: the far arm and leg inferred), three seeds; `solve_score
# --live --filter none --no-foot-lock` scores the live solve one frame at a
# time, `reflecta convert --filter none --no-foot-lock` the whole take's,
# both against the truth. Checks, on the mean over the seeds: the live
# solve's true error at most 2.77 cm and at most 0.36 cm above the whole
# take's (2.71 and +0.30 with four fit iterations on the live sample; 2.82
# and +0.41 with two, as the whole take's passes use).
set -u
BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
TMP=${RF_TMP:-/tmp}/it_solve_live_truth
TRUTH=$(dirname "$BIN")/bench/solve_truth
SCORE=$(dirname "$BIN")/bench/solve_score
for x in "$TRUTH" "$SCORE"; do
    if [ ! -x "$x" ]; then
        echo "skipped: $x is not built"
        exit 77
    fi
done
rm -rf "$TMP"
mkdir -p "$TMP"
fail=0
check() {
    if awk -v a="$2" -v b="$3" 'BEGIN {exit !(a != "" && a <= b)}'; then
        echo "ok   $1: $2 <= $3"
    else
        echo "FAIL $1: $2 (at most $3)"
        fail=1
    fi
}

"$TRUTH" motion "$TMP/m.bvh" || { echo "FAIL solve_truth motion"; exit 1; }
whole_sum=0
live_sum=0
for seed in 1 2 3; do
    t=$TMP/v90.s$seed
    "$TRUTH" make "$TMP/m.bvh" "$t.mocap" "$t.truth.mocap" --view 90 --seed $seed \
        --noise "$DATA/Ges01_wavehand.csv" 2>>"$TMP/truth.log" || { echo "FAIL solve_truth make"; exit 1; }
    "$BIN" convert -q "$t.mocap" "$t.bvh" --rig kinect --filter none --no-foot-lock ||
        { echo "FAIL convert $t.mocap"; exit 1; }
    whole=$("$SCORE" "$t.bvh" "$t.truth.mocap" | sed -n 's/^mean_cm=//p')
    live=$("$SCORE" --live "$t.mocap" "$t.truth.mocap" --filter none --no-foot-lock |
        sed -n 's/^mean_cm=//p')
    echo "procedural, 90 degrees, seed $seed: whole take ${whole:-?} cm, live ${live:-?} cm (mean true error)"
    [ -n "$whole" ] && [ -n "$live" ] || { echo "FAIL no score for seed $seed"; exit 1; }
    whole_sum=$(awk -v a="$whole_sum" -v b="$whole" 'BEGIN {print a + b}')
    live_sum=$(awk -v a="$live_sum" -v b="$live" 'BEGIN {print a + b}')
done
live=$(awk -v a="$live_sum" 'BEGIN {printf "%.3f", a / 3}')
gap=$(awk -v a="$live_sum" -v b="$whole_sum" 'BEGIN {printf "%.3f", (a - b) / 3}')
check "live true error, mean of 3 seeds (cm)" "$live" 2.77
check "live minus whole take, mean of 3 seeds (cm)" "$gap" 0.36
exit $fail
