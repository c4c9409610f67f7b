#!/bin/bash
# it_bvh_blender.sh - the BVH export against real peers.
#
# Every Kinect capture (all of $RF_SHARED_DATA/kinect2_csv when it exists,
# else the vendored Ges01 copy) and the NTU fixtures are converted with each
# rig (kinect, mecanim, mixamo); Blender imports every file we write
# (tests/blender_fk.py, one Blender run for all of them) and reports the
# world head of every pose bone per frame. Checks, per file:
#   - Blender's joints match the input's tracked joints after one rigid
#     alignment for the whole take (issue 13's figures): the default export
#     mean <= 1.4 cm, 95th percentile <= 4.5 cm; the solve alone (--filter
#     none, kinect rig, every capture) mean <= 1.2 cm, p95 <= 4.2 cm;
#   - Blender's joints match our own FK of the written file (rf_bvh_fk,
#     through `test_skeleton --bvh-fk`) within 0.1 mm;
#   - `assimp info` imports it (exit 0).
# Several bodies (two_bodies.skeleton) give one file per body, each checked
# against its own body. The CMU round trip: `reflecta convert in.bvh
# out.bvh` keeps every channel within 1e-4, Blender shows the same pose for
# both at 10 sampled frames, and `reflecta info` reads the result.
# Exit 77 (skip) without Blender.
set -u

if ! command -v blender >/dev/null 2>&1; then
    echo "skipped: blender is not installed"
    exit 77
fi
BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
SHARED=${RF_SHARED_DATA:-}
TMP=${RF_TMP:-/tmp}/it_bvh_blender
FK=$(dirname "$BIN")/tests/test_skeleton
PY="$SRC/tests/blender_fk.py"
if [ ! -x "$FK" ]; then
    echo "skipped: $FK (our FK helper) is not built"
    exit 77
fi
rm -rf "$TMP"
mkdir -p "$TMP"
: >"$TMP/jobs.txt"
: >"$TMP/checks.txt"
fail=0
start=$(date +%s)

# Limits of the check lines queued next (cm): mean, p95.
LIMIT="1.4 4.5"

# convert IN FORMAT BODY RIG NAME [options]: writes NAME.bvh, our FK of it,
# a Blender job and a check line.
convert() {
    local in=$1 fmt=$2 body=$3 rig=$4 name=$5
    shift 5
    if ! "$BIN" convert -q "$in" "$TMP/$name.bvh" --rig "$rig" "$@"; then
        echo "FAIL: reflecta convert $in --rig $rig $*"
        fail=1
        return
    fi
    queue "$in" "$fmt" "$body" "$rig" "$name"
}

queue() {
    local in=$1 fmt=$2 body=$3 rig=$4 name=$5
    if ! "$FK" --bvh-fk "$TMP/$name.bvh" "$TMP/$name.ours" 0.01; then
        echo "FAIL: our FK of $name.bvh"
        fail=1
        return
    fi
    echo "$TMP/$name.bvh $TMP/$name.bl 0.01" >>"$TMP/jobs.txt"
    echo "$in $fmt $body $rig 30 $TMP/$name.bl $TMP/$name.ours $LIMIT" >>"$TMP/checks.txt"
}

captures=()
if [ -n "$SHARED" ] && [ -d "$SHARED/kinect2_csv" ]; then
    for f in "$SHARED"/kinect2_csv/*.csv; do
        captures+=("$f")
    done
else
    echo "note: $SHARED/kinect2_csv not found; using the vendored Ges01 copy only"
    captures+=("$DATA/Ges01_wavehand.csv")
fi
for rig in kinect mecanim mixamo; do
    for f in "${captures[@]}"; do
        convert "$f" csv 0 "$rig" "$(basename "$f" .csv).$rig" --fps 30
    done
    convert "$DATA/ntu_pose.skeleton" ntu 0 "$rig" "ntu_pose.$rig"
done
# The solve alone: the fit, without the smoother.
LIMIT="1.2 4.2"
for f in "${captures[@]}"; do
    convert "$f" csv 0 kinect "$(basename "$f" .csv).solve" --fps 30 --filter none
done
LIMIT="1.4 4.5"

# Two bodies: one file per body, and the output itself is body 1.
if [ -f "$DATA/two_bodies.skeleton" ]; then
    if "$BIN" convert -q "$DATA/two_bodies.skeleton" "$TMP/two.bvh" --rig mecanim; then
        for k in 1 2; do
            if [ -f "$TMP/two.body$k.bvh" ]; then
                queue "$DATA/two_bodies.skeleton" ntu $((k - 1)) mecanim "two.body$k"
            else
                echo "FAIL: two.body$k.bvh was not written"
                fail=1
            fi
        done
        if ! cmp -s "$TMP/two.bvh" "$TMP/two.body1.bvh"; then
            echo "FAIL: two.bvh differs from two.body1.bvh"
            fail=1
        fi
    else
        echo "FAIL: reflecta convert two_bodies.skeleton"
        fail=1
    fi
fi

# The CMU round trip: the document as it is.
cmu=""
if [ -n "$SHARED" ] && [ -f "$SHARED/bvh/cmu_01_01.bvh" ]; then
    cmu="$SHARED/bvh/cmu_01_01.bvh"
    if "$BIN" convert -q "$cmu" "$TMP/cmu_rt.bvh" && "$BIN" info "$TMP/cmu_rt.bvh" >/dev/null; then
        frames=$(awk '/^Frames:/ {print $2}' "$cmu")
        sample=$(awk -v n="$frames" 'BEGIN {for (i = 0; i < 10; i++) printf "%s%d", i ? "," : "", int(i * (n - 1) / 9)}')
        # CMU units are 1/0.45 inch.
        echo "$cmu $TMP/cmu_in.bl 0.05644444 $sample" >>"$TMP/jobs.txt"
        echo "$TMP/cmu_rt.bvh $TMP/cmu_rt.bl 0.05644444 $sample" >>"$TMP/jobs.txt"
    else
        echo "FAIL: reflecta convert/info of the CMU round trip"
        fail=1
        cmu=""
    fi
else
    echo "note: cmu_01_01.bvh not found; no round trip"
fi

blender -b --factory-startup --python "$PY" -- dump "$TMP/jobs.txt" >"$TMP/blender.log" 2>&1
while read -r bvh out scale rest; do
    if [ ! -s "$out" ]; then
        echo "FAIL: Blender did not import $bvh (see $TMP/blender.log)"
        fail=1
    fi
done <"$TMP/jobs.txt"

echo "FK of the exported BVH in Blender against the input (one rigid alignment a take):"
while read -r line; do
    # shellcheck disable=SC2086
    python3 "$PY" check $line || fail=1
done <"$TMP/checks.txt"

if [ -n "$cmu" ]; then
    echo "CMU round trip:"
    python3 "$PY" channels "$cmu" "$TMP/cmu_rt.bvh" 1e-4 || fail=1
    python3 "$PY" same "$TMP/cmu_in.bl" "$TMP/cmu_rt.bl" 1e-4 || fail=1
fi

if command -v assimp >/dev/null 2>&1; then
    bad=0
    count=0
    for f in "$TMP"/*.bvh; do
        count=$((count + 1))
        if ! assimp info "$f" >/dev/null 2>&1; then
            echo "FAIL: assimp info $(basename "$f")"
            bad=1
        fi
    done
    [ $bad = 0 ] && echo "ok   assimp info imports all $count files"
    fail=$((fail | bad))
else
    echo "note: assimp not installed; not checked"
fi

echo "it_bvh_blender: $(($(date +%s) - start)) s"
if [ $fail != 0 ]; then
    echo "it_bvh_blender: FAILED"
    exit 1
fi
echo "it_bvh_blender: all checks passed"
exit 0
