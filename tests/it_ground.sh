#!/bin/bash
# it_ground.sh - the floor, the standard space and the contacts against real
# peers, on the real capture Ges01 (tests/data):
#   - Blender imports the default glTF (mecanim) and BVH (--rig kinect): the
#     lowest toe over the take is on the floor (|z| <= 1 cm), the root
#     starts over the origin (<= 2 cm across the floor) at hip height, and
#     the performer faces Blender's front (-Y: the left hip at +X);
#     --space camera keeps the sensor's space (feet about 1 m below the
#     origin, the figure metres away); --plant-feet: every frame's lowest
#     toe on the floor (<= 1.5 cm), though the captured hips rise 9 cm;
#   - the Unity clip: the root's first key over the origin at hip height,
#     the hips turned to face Unity's +Z;
#   - contacts and the floor in a .mocap: `protoc --decode` shows them, and
#     the take JSON converted from it carries the same ones;
#   - feet during the detected contacts (bench/solve's solve_score, on the
#     fixtures and, when ../shared/data is there, every shared capture): the
#     default export's skate at most 1 cm/s and penetration at most 5 mm,
#     Ges01's toes within 15 mm and heels within 35 mm of the capture's
#     though its hips rise 9 cm, and --no-foot-lock skates more on Ges01 (so
#     the measure can fail);
#   - with ../shared/data: a performer who moves about the room (the CMU
#     truth 01_01 made Kinect-like by bench/solve's solve_truth, seen from
#     0 and 90 degrees): the floor found within 2 degrees of the truth's,
#     and the default export's feet during the truth's contacts skating at
#     most 6 cm/s and no more than the truth's own Foot joints do then (a
#     walk's feet roll and turn within a contact: 6.3 cm/s on cmu_01_01;
#     1 cm/s is the target on the standing captures), the live path's too.
# Exit 77 (skip) only when Blender or protoc is absent and nothing failed.
set -u
BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
PROTO=${RF_PROTO_DIR:-$SRC/proto}
TMP=${RF_TMP:-/tmp}/it_ground
HELPER=$(dirname "$BIN")/tests/test_ground
SCORE=$(dirname "$BIN")/bench/solve_score
SHARED=${RF_SHARED_DATA:-$SRC/../shared/data}
GES="$DATA/Ges01_wavehand.csv"
rm -rf "$TMP"
mkdir -p "$TMP"
fail=0
skipped=0

run() {
    if ! "$@"; then
        echo "FAIL: $*"
        fail=1
    fi
}
run "$BIN" convert -q "$GES" "$TMP/ges01.glb"
run "$BIN" convert -q "$GES" "$TMP/ges01.bvh" --rig kinect
run "$BIN" convert -q "$GES" "$TMP/camera.glb" --space camera --no-foot-lock
run "$BIN" convert -q "$GES" "$TMP/ges01.anim"
run "$BIN" convert -q "$GES" "$TMP/plant.bvh" --rig kinect --plant-feet

# ---- Blender ----
if ! command -v blender >/dev/null 2>&1; then
    echo "note: blender not installed; the imports not checked"
    skipped=1
else
    for f in ges01.glb:gltf ges01.bvh:bvh camera.glb:gltf plant.bvh:bvh; do
        file=${f%%:*}
        kind=${f##*:}
        blender -b --factory-startup --python "$SRC/tests/blender_ground.py" -- \
            "$TMP/$file" "$kind" "$TMP/$file.ground" >"$TMP/$file.log" 2>&1
        if [ ! -s "$TMP/$file.ground" ]; then
            echo "FAIL: Blender did not import $file (see $TMP/$file.log)"
            fail=1
        fi
    done
    python3 - "$TMP" <<'PY' || fail=1
import math, os, sys
tmp = sys.argv[1]
def read(name):
    out = {}
    for line in open(os.path.join(tmp, name)):
        k, *v = line.split()
        out[k] = [float(x) for x in v]
    return out
bad = 0
for name in ("ges01.glb", "ges01.bvh"):
    if not os.path.exists(os.path.join(tmp, name + ".ground")):
        continue
    g = read(name + ".ground")
    low, (x, y, z), lr = g["lowest_toe"][0], g["root"], g["left_right"][0]
    ok = abs(low) <= 0.01 and math.hypot(x, y) <= 0.02 and 0.6 <= z <= 1.2 and lr > 0.1
    print("%s %-10s Blender: lowest toe %+.1f mm, root at (%.3f, %.3f) m across the floor, "
          "%.3f m up, left hip %+.3f m along X" % ("ok  " if ok else "FAIL", name, 1000 * low,
                                                  x, y, z, lr))
    bad |= not ok
# Ges01's hips rise 9 cm while the feet stay on the floor (Kinect stretches
# the legs as the arm goes up): by default the root follows and the heels
# lift about the held toes, the root dropping what more than 4.5 cm needs;
# --plant-feet lowers the root instead and every frame stands.
if os.path.exists(os.path.join(tmp, "plant.bvh.ground")):
    f0 = read("ges01.bvh.ground")["float_toe"][0] if os.path.exists(
        os.path.join(tmp, "ges01.bvh.ground")) else float("nan")
    g = read("plant.bvh.ground")
    low, high = g["lowest_toe"][0], g["float_toe"][0]
    ok = abs(low) <= 0.01 and high <= 0.015
    print("%s plant.bvh  --plant-feet, Blender: every frame's lowest toe within %+.1f..%+.1f mm "
          "of the floor (at most 15; the default's rises to %.1f mm)" %
          ("ok  " if ok else "FAIL", 1000 * low, 1000 * high, 1000 * f0))
    bad |= not ok
if os.path.exists(os.path.join(tmp, "camera.glb.ground")):
    g = read("camera.glb.ground")
    low, (x, y, z) = g["lowest_toe"][0], g["root"]
    ok = low < -0.8 and math.hypot(x, y) > 2.0
    print("%s camera.glb --space camera: lowest toe %+.3f m, root %.2f m from the origin" %
          ("ok  " if ok else "FAIL", low, math.hypot(x, y)))
    bad |= not ok
sys.exit(1 if bad else 0)
PY
fi

# ---- the Unity clip ----
python3 - "$TMP/ges01.anim" <<'PY' || fail=1
import re, sys
text = open(sys.argv[1]).read()
pos = text.split("m_PositionCurves:")[1].split("m_ScaleCurves:")[0]
x, y, z = (float(v) for v in re.search(r"value: \{x: ([-\d.e]+), y: ([-\d.e]+), z: ([-\d.e]+)\}", pos).groups())
rot = text.split("m_RotationCurves:")[1].split("m_CompressedRotationCurves:")[0]
block = rot.split("path: Hips\n")[0]
q = [float(v) for v in re.findall(r"value: \{x: ([-\d.e]+), y: ([-\d.e]+), z: ([-\d.e]+), w: ([-\d.e]+)\}", block)[-1]]
# The rig's T-pose faces -Z after the writer's z -> -z: facing Unity's +Z is
# a half turn of the hips about Y.
ok = abs(x) <= 0.02 and abs(z) <= 0.02 and 0.6 <= y <= 1.2 and abs(q[1]) > 0.9
print("%s ges01.anim root key (%.3f, %.3f, %.3f) m, hips (%.2f, %.2f, %.2f, %.2f)" %
      ("ok  " if ok else "FAIL", x, y, z, *q))
sys.exit(0 if ok else 1)
PY

# ---- contacts in .mocap and JSON ----
if [ ! -x "$HELPER" ]; then
    echo "FAIL: $HELPER not built"
    fail=1
elif ! command -v protoc >/dev/null 2>&1; then
    echo "note: protoc not installed; .mocap not decoded"
    skipped=1
else
    run "$HELPER" --contact-take "$GES" "$TMP/contacts.mocap"
    run "$BIN" convert -q "$TMP/contacts.mocap" "$TMP/contacts.json"
    # The command writes the same contacts and floor with --contacts.
    run "$BIN" convert -q "$GES" "$TMP/cli.mocap" --contacts
    if cmp -s "$TMP/cli.mocap" "$TMP/contacts.mocap"; then
        echo "ok   convert --contacts writes the .mocap the detector's take gives"
    else
        echo "FAIL: convert --contacts differs from the detector's take (cli.mocap, contacts.mocap)"
        fail=1
    fi
    if "$BIN" convert -q "$GES" "$TMP/cli.bvh" --contacts 2>"$TMP/cli.err" ||
        ! grep -q 'cannot carry contacts' "$TMP/cli.err" || [ -e "$TMP/cli.bvh" ]; then
        echo "FAIL: convert --contacts to .bvh should be refused (see $TMP/cli.err)"
        fail=1
    fi
    protoc --proto_path="$PROTO" --decode=reflecta.mocap.Take "$PROTO/mocap.proto" \
        <"$TMP/contacts.mocap" >"$TMP/contacts.txt" 2>"$TMP/protoc.log" || {
        echo "FAIL: protoc --decode (see $TMP/protoc.log)"
        fail=1
    }
    python3 - "$TMP/contacts.txt" "$TMP/contacts.json" <<'PY' || fail=1
import json, re, sys
text = open(sys.argv[1]).read()
doc = json.load(open(sys.argv[2]))
plane = [float(v) for v in re.findall(r"floor_clip_plane: ([-\d.e]+)", text)]
codes = [int(v) for v in re.findall(r"\bcontact: (\d+)", text)]
bodies = [b for f in doc["frames"] for b in f["bodies"]]
both = sum(1 for b in bodies if b["contact"]["left"] and b["contact"]["right"])
some = sum(1 for b in bodies if b["contact"]["left"] or b["contact"]["right"])
ok = (len(plane) == 4 and doc["meta"]["floor"] is not None and
      all(abs(a - b) < 1e-6 for a, b in zip(plane, doc["meta"]["floor"])) and
      len(codes) == some and codes.count(3) == both and some > 0.5 * len(bodies))
print("%s contacts: protoc sees floor_clip_plane %s and %d bodies with a contact (%d both "
      "feet); the JSON %d and %d of %d" % ("ok  " if ok else "FAIL",
      " ".join("%.4f" % p for p in plane), len(codes), codes.count(3), some, both, len(bodies)))
sys.exit(0 if ok else 1)
PY
fi

# ---- feet during contacts ----
get() { sed -n "s/^$2=//p" "$1"; }
feet() { # NAME TAKE [convert options...]: prints "skate pen"
    local name=$1 take=$2
    shift 2
    "$BIN" convert -q "$take" "$TMP/feet_$name.bvh" --rig kinect "$@" &&
        "$SCORE" "$TMP/feet_$name.bvh" "$take" >"$TMP/feet_$name.score" &&
        echo "$(get "$TMP/feet_$name.score" skate_cms) $(get "$TMP/feet_$name.score" penetration_mm)"
}
if [ ! -x "$SCORE" ]; then
    echo "FAIL: $SCORE not built"
    fail=1
else
    takes=("$DATA/Ges01_wavehand.csv" "$DATA/Ges06_chickenwing.csv")
    for f in Ges01_wavehand Ges02_balancinghands Ges03_drawlines Ges04_comehere \
        Ges05_demopoint Ges06_chickenwing; do
        [ -f "$SHARED/kinect2_csv/$f.csv" ] && takes+=("$SHARED/kinect2_csv/$f.csv")
    done
    for t in "${takes[@]}"; do
        n=$(basename "$(dirname "$t")")_$(basename "$t" .csv)
        if ! r=$(feet "$n" "$t") || [ -z "$r" ]; then
            echo "FAIL: feet of $t not measured (see $TMP/feet_$n.score)"
            fail=1
            continue
        fi
        read -r skate pen <<<"$r"
        if awk -v s="$skate" -v p="$pen" 'BEGIN { exit !(s <= 1.0 && p <= 5.0) }'; then
            echo "ok   feet $n: skate $skate cm/s, penetration $pen mm during contacts"
        else
            echo "FAIL feet $n: skate $skate cm/s (at most 1), penetration $pen mm (at most 5)"
            fail=1
        fi
    done
    # Ges01's legs cannot reach the floor while its hips rise: the toes stay
    # down (solve_score's lift against the captured Foot joint) and the
    # heels lift at most 3.5 cm (heel lift against where the captured ankle
    # stands); before the heel pivot and the bounded drop: 60 and 42 mm.
    n=$(basename "$(dirname "$GES")")_$(basename "$GES" .csv)
    lift=$(get "$TMP/feet_$n.score" lift_max_mm)
    heel=$(get "$TMP/feet_$n.score" heel_lift_max_mm)
    if awk -v l="${lift:-1e9}" -v h="${heel:-1e9}" 'BEGIN { exit !(l <= 15 && h <= 35) }'; then
        echo "ok   feet Ges01: toe at most $lift mm, heel at most $heel mm above the capture's"
    else
        echo "FAIL feet Ges01: toe ${lift:-?} mm (at most 15), heel ${heel:-?} mm (at most 35) above the capture's"
        fail=1
    fi
    if r=$(feet nolock "$GES" --no-foot-lock) && read -r skate pen <<<"$r" &&
        awk -v s="$skate" 'BEGIN { exit !(s > 1.0) }'; then
        echo "ok   feet --no-foot-lock on Ges01 skates $skate cm/s: the lock is what holds them"
    else
        echo "FAIL: --no-foot-lock on Ges01 should skate over 1 cm/s (got '${r:-}')"
        fail=1
    fi
fi

# ---- a performer who moves about: the floor and the feet against a truth ----
TRUTHGEN=$(dirname "$BIN")/bench/solve_truth
if [ -f "$SHARED/bvh/cmu_01_01.bvh" ] && [ -x "$TRUTHGEN" ] && [ -x "$SCORE" ]; then
    noise=()
    for f in "$SHARED"/kinect2_csv/Ges0*.csv; do noise+=(--noise "$f"); done
    for v in 0 90; do
        t="$TMP/cmu.v$v"
        if ! "$TRUTHGEN" make "$SHARED/bvh/cmu_01_01.bvh" "$t.mocap" "$t.truth.mocap" --view $v \
            "${noise[@]}" 2>"$t.log" ||
            ! "$BIN" convert -q "$t.mocap" "$t.json" --contacts ||
            ! "$BIN" convert -q "$t.truth.mocap" "$t.truth.json" --contacts ||
            ! "$BIN" convert -q "$t.mocap" "$t.bvh" --rig kinect ||
            ! "$SCORE" "$t.bvh" "$t.truth.mocap" >"$t.score" ||
            ! "$BIN" convert -q "$t.truth.mocap" "$t.own.bvh" --rig kinect --filter none \
                --no-foot-lock ||
            ! "$SCORE" "$t.own.bvh" "$t.truth.mocap" >"$t.own.score" ||
            ! "$SCORE" --live "$t.mocap" "$t.truth.mocap" >"$t.live.score"; then
            echo "FAIL: the moving performer at $v degrees (see $t.log)"
            fail=1
            continue
        fi
        python3 - "$t.json" "$t.truth.json" "$(get "$t.score" skate_cms)" "$v" \
            "$(get "$t.own.score" skate_cms)" "$(get "$t.live.score" skate_cms)" <<'PY' || fail=1
import json, math, sys
a = json.load(open(sys.argv[1]))["meta"]["floor"]
b = json.load(open(sys.argv[2]))["meta"]["floor"]
deg = math.degrees(math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(a[:3], b[:3]))))))
skate, own, live = float(sys.argv[3]), float(sys.argv[5]), float(sys.argv[6])
# A walking performer's feet roll and turn while the detector calls them in
# contact: the truth's own Foot joints travel `own` cm/s then (6.3 on
# cmu_01_01). The export, from the noisy take, must hold them no worse
# than that (the lock adds no travel of its own, whatever the view), and
# within 6 cm/s (without the lock: 10 at 90 degrees).
# Live (solve_score --live: the live chain, solve and foot lock frame by
# frame) likewise: at 90 degrees the far foot is hidden for long spells, and
# a lock that let go of it followed the solve's guess (7.4 cm/s before the
# hidden foot's lock held on).
ok = deg <= 2.0 and own > 0 and skate <= min(own, 6.0) and live <= min(own, 6.0)
print("%s moving performer, %s degrees: floor %.2f degrees from the truth's (at most 2), feet "
      "skate %.2f cm/s, live %.2f, during the truth's contacts (at most 6 and the truth's own "
      "%.2f)" % ("ok  " if ok else "FAIL", sys.argv[4], deg, skate, live, own))
sys.exit(0 if ok else 1)
PY
    done
else
    echo "note: ../shared/data/bvh/cmu_01_01.bvh absent: the moving performer not checked"
fi

if [ $fail != 0 ]; then
    echo "it_ground: FAILED"
    exit 1
fi
if [ $skipped != 0 ]; then
    echo "it_ground: passed, but a peer is missing (skipped)"
    exit 77
fi
echo "it_ground: passed"
