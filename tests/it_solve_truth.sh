#!/bin/bash
# it_solve_truth.sh - the solve and the offline smoother against a known
# truth (issue 13). bench/solve's solve_truth makes Kinect-like takes of its
# procedural motion seen from 45 and 90 degrees (noise and bone-length
# variation measured on the vendored Ges01 capture, self-occlusion);
# `reflecta convert --rig kinect` exports them; solve_score compares our FK
# of the BVH with the truth after one similarity alignment. Checks:
#   - the default export's true error: at most 1.27 cm mean at 0 degrees
#     (1.37 before the fit discounted bone-length excursions, 1.18 with);
#     at most 1.33 cm mean at 45 degrees (the issue's target is 2.0; main
#     reaches 1.25, 1.40 before the excursions were discounted); at 90
#     degrees at most 1.77 cm (the issue's target is 2.0; main reaches
#     1.69 since hidden joints are bounded behind the torso, 1.85 before;
#     1.94 before the excursions were discounted, since the takes carry
#     Kinect's bone-length tails, 1.89 before those; 2.00 before the
#     whole-take fit's later passes and the hidden-leg prior, 2.74 before
#     the fit followed hidden limbs, 4.4 before it used inferred joints
#     across the ray);
#   - the smoother lowers the true error against --filter none on both;
#   - on Ges06 (fast arms; vendored in tests/data) and, with ../shared/data,
#     Ges03, the default export adds at most 3 mm mean to --filter none
#     against the capture, and the smoother rejects at most 25 outliers on
#     Ges06 (it rejected 30 samples of the fast arms before).
set -u
BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
SHARED=${RF_SHARED_DATA:-}
TMP=${RF_TMP:-/tmp}/it_solve_truth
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

mean_of() { sed -n 's/^mean_cm=//p' "$1"; }
# le A B: A <= B (decimals)
le() { awk -v a="$1" -v b="$2" 'BEGIN {exit !(a != "" && a <= b)}'; }

if ! "$TRUTH" motion "$TMP/motion.bvh"; then
    echo "FAIL: solve_truth motion"
    exit 1
fi
for view in 0 45 90; do
    # At 0 and 45 degrees the bone-length excursions dominate: 1.37 and
    # 1.40 cm while the fit followed the joints' lengths, 1.18 and 1.25
    # with its targets moved back toward the rest lengths (solve.c,
    # FIT_LEN_GAIN).
    # At 90 degrees the far arm and leg are hidden: 1.85 cm while the fit
    # let a joint the torso hides come up to where the sensor reports it,
    # 1.69 with its bound 5 cm further back (solve.c, FIT_HIDDEN_BACK_M).
    bound=1.33
    [ $view = 0 ] && bound=1.27
    [ $view = 90 ] && bound=1.77
    t=$TMP/side$view
    if ! "$TRUTH" make "$TMP/motion.bvh" "$t.mocap" "$t.truth.mocap" --view $view \
        --noise "$DATA/Ges01_wavehand.csv" 2>"$t.log"; then
        echo "FAIL: solve_truth make --view $view: $(cat "$t.log")"
        fail=1
        continue
    fi
    if ! "$BIN" convert -q "$t.mocap" "$t.bvh" --rig kinect ||
        ! "$BIN" convert -q "$t.mocap" "$t.none.bvh" --rig kinect --filter none ||
        ! "$SCORE" "$t.bvh" "$t.truth.mocap" >"$t.score" ||
        ! "$SCORE" "$t.none.bvh" "$t.truth.mocap" >"$t.none.score"; then
        echo "FAIL: converting or scoring the $view degree take"
        fail=1
        continue
    fi
    d=$(mean_of "$t.score")
    n=$(mean_of "$t.none.score")
    if le "$d" $bound; then
        echo "ok   $view degrees: default export true error $d cm mean (bound $bound)"
    else
        echo "FAIL $view degrees: default export true error $d cm mean > $bound"
        fail=1
    fi
    if le "$d" "$n"; then
        echo "ok   $view degrees: the smoother lowers the true error ($n -> $d cm)"
    else
        echo "FAIL $view degrees: the smoother raises the true error ($n -> $d cm)"
        fail=1
    fi
done

# Issue 13's plain fit (solve_score --plain: free joints at median bone
# lengths, fitted per frame to the Tracked joints): on the truth itself it
# must give the truth back; on the synthetic take it must not match the
# Tracked joints much better than on the capture whose noise and lengths
# the take was made from (Kinect's bone-length tails: without them the
# plain fit was 0.76 cm on side45 against Ges01's 0.70, with them 0.82);
# and the rig solve (alone, no foot lock) stays within 0.4 cm mean of it on
# Ges06 (0.26 when this check was added: the rigid pelvis and shoulder
# girdle, mostly).
plain_of() { "$SCORE" --plain "$1" "$2" | sed -n 's/^mean_cm=//p'; }
c=$TMP/clean45
if "$TRUTH" make "$TMP/motion.bvh" "$c.mocap" "$c.truth.mocap" --view 45 --clean \
    --noise "$DATA/Ges01_wavehand.csv" 2>"$c.log"; then
    pc=$(plain_of "$c.mocap" "$c.truth.mocap")
    if le "$pc" 0.05; then
        echo "ok   plain fit of the clean truth: $pc cm mean"
    else
        echo "FAIL plain fit of the clean truth: ${pc:-no score} cm mean > 0.05"
        fail=1
    fi
else
    echo "FAIL: solve_truth make --clean: $(cat "$c.log")"
    fail=1
fi
ps=$(plain_of "$TMP/side45.mocap" "$TMP/side45.mocap")
pg=$(plain_of "$DATA/Ges01_wavehand.csv" "$DATA/Ges01_wavehand.csv")
if [ -n "$ps" ] && [ -n "$pg" ] && awk -v a="$ps" -v b="$pg" 'BEGIN {exit !(a >= 1.1 * b)}'; then
    echo "ok   the synthetic take is not easier than Ges01: plain fit $ps cm against $pg"
else
    echo "FAIL the synthetic take is easier than Ges01: plain fit ${ps:-?} cm, Ges01 ${pg:-?} (want >= 1.1 x)"
    fail=1
fi
g=$TMP/Ges06_nolock
p6=$(plain_of "$DATA/Ges06_chickenwing.csv" "$DATA/Ges06_chickenwing.csv")
if "$BIN" convert -q "$DATA/Ges06_chickenwing.csv" "$g.bvh" --rig kinect --filter none \
    --no-foot-lock && "$SCORE" "$g.bvh" "$DATA/Ges06_chickenwing.csv" >"$g.score" &&
    awk -v a="$(mean_of "$g.score")" -v b="$p6" 'BEGIN {exit !(b != "" && a <= b + 0.4)}'; then
    echo "ok   Ges06: the solve alone $(mean_of "$g.score") cm, the plain fit $p6 (within 0.4)"
else
    echo "FAIL Ges06: the solve alone $(mean_of "$g.score" 2>/dev/null) cm, the plain fit ${p6:-?} (want within 0.4)"
    fail=1
fi

caps=("$DATA/Ges06_chickenwing.csv")
if [ -n "$SHARED" ] && [ -f "$SHARED/kinect2_csv/Ges03_drawlines.csv" ]; then
    caps+=("$SHARED/kinect2_csv/Ges03_drawlines.csv")
else
    echo "note: $SHARED/kinect2_csv not found; Ges03 not checked"
fi
for f in "${caps[@]}"; do
    name=$(basename "$f" .csv)
    c=$TMP/$name
    if ! "$BIN" convert "$f" "$c.bvh" --rig kinect >"$c.log" 2>&1 ||
        ! "$BIN" convert -q "$f" "$c.none.bvh" --rig kinect --filter none ||
        ! "$SCORE" "$c.bvh" "$f" >"$c.score" || ! "$SCORE" "$c.none.bvh" "$f" >"$c.none.score"; then
        echo "FAIL: converting or scoring $name"
        fail=1
        continue
    fi
    d=$(mean_of "$c.score")
    n=$(mean_of "$c.none.score")
    added=$(awk -v d="$d" -v n="$n" 'BEGIN {printf "%.2f", (d - n) * 10}')
    if le "$added" 3.0; then
        echo "ok   $name: the smoother adds $added mm to the error against the capture ($n -> $d cm)"
    else
        echo "FAIL $name: the smoother adds $added mm > 3 mm ($n -> $d cm)"
        fail=1
    fi
    outliers=$(grep -o '[0-9]* outliers rejected' "$c.log" | grep -o '^[0-9]*')
    if [ "$name" = Ges06_chickenwing ]; then
        if le "${outliers:-x}" 25; then
            echo "ok   $name: $outliers outliers rejected"
        else
            echo "FAIL $name: ${outliers:-no count of} outliers rejected (> 25: fast arms taken for glitches)"
            fail=1
        fi
    fi
done

if [ $fail != 0 ]; then
    echo "it_solve_truth: FAILED"
    exit 1
fi
echo "it_solve_truth: all checks passed"
exit 0
