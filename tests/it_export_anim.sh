#!/bin/bash
# it_export_anim.sh - the Unity .anim export against real Unity clips.
#
# Clips from the real Kinect capture Ges01 (each rig, resampled to 5 fps:
# Unity's YAML is verbose and PyYAML slow), the NTU fixtures (one body at
# the take's rate; two bodies: a clip each),
# the capture with a synthetic Kinect face (ARKit and Mixamo names, another
# face path), the reflecta-2015 style (with the face, and another avatar
# root, at the style's 25 fps), the user's own transform paths (--paths)
# and a legacy clip (--keys all), then the keyframe reduction of Ges01 at
# 30 fps (below). Each is
# parsed with PyYAML, Unity's !u! tags accepted, and compared with the real
# clips in $RF_SHARED_DATA/unity_anim by tests/unity_anim_check.py: the same
# key sets, keys on the clip's grid (the take's span at its rate; for the
# gap-free NTU take the take's own frame count), every frame with --keys
# all, unit and sign-continuous quaternions, binding hashes,
# blend-shape weights 0..100. Exit 77 (skip) without PyYAML or the real
# clips.
set -u

BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
SHARED=${RF_SHARED_DATA:-}
TMP=${RF_TMP:-/tmp}/it_export_anim
HELPER=$(dirname "$BIN")/tests/test_gltf
CHECK="$SRC/tests/unity_anim_check.py"
REAL="$SHARED/unity_anim"
if ! python3 -c "import yaml" 2>/dev/null; then
    echo "skipped: python3-yaml is not installed"
    exit 77
fi
if [ -z "$SHARED" ] || [ ! -d "$REAL" ]; then
    echo "skipped: no real Unity clips ($REAL)"
    exit 77
fi
if [ ! -x "$HELPER" ]; then
    echo "skipped: $HELPER (the take helper) is not built"
    exit 77
fi
rm -rf "$TMP"
mkdir -p "$TMP"
fail=0
start=$(date +%s)
GES="$DATA/Ges01_wavehand.csv"
SMALL="$DATA/kinect_small.csv"
NTU="$DATA/ntu_pose.skeleton"

# Grid frames of a take at fps: its span at that rate, plus one.
span_us() {
    "$BIN" info "$1" | awk '/^duration:/ {printf "%.0f", $2 * 1e6}'
}
grid() {
    python3 -c "import math, sys; print(int(math.floor($1 * 1e-6 * $2 + 0.02)) + 1)"
}
ges_us=$(span_us "$GES")

# NAME IN FRAMES FPS "CHECK OPTIONS" [convert options]
clip() {
    local name=$1 in=$2 frames=$3 fps=$4 copts=$5
    shift 5
    if ! "$BIN" convert -q "$in" "$TMP/$name.anim" "$@"; then
        echo "FAIL: reflecta convert $(basename "$in") $name.anim $*"
        fail=1
        return
    fi
    # shellcheck disable=SC2086
    python3 "$CHECK" "$REAL" "$TMP/$name.anim" "$frames" "$fps" $copts || fail=1
}

if ! "$HELPER" --face-take "$GES" "$TMP/face.mocap"; then
    echo "FAIL: making the face take"
    fail=1
fi
printf '%s\n' "# the avatar's transforms" "Armature/Hips" "Armature/Hips/Spine" \
    "Armature/Hips/Spine/Chest" "LeftUpperArm = Armature/Hips/Spine/Chest/L_Shoulder/L Arm" \
    "Armature/Hips/Spine/Chest/L_Shoulder/L Arm/LeftLowerArm" "Armature/Hips/Ponytail" \
    >"$TMP/paths.txt"

clip ges01.mecanim "$GES" "$(grid "$ges_us" 5)" 5 "--positions 1" --fps 5
clip ges01.mixamo "$GES" "$(grid "$ges_us" 5)" 5 "--positions 1 --paths-prefix mixamorig:Hips" \
    --rig mixamo --fps 5
clip ges01.kinect "$GES" "$(grid "$ges_us" 5)" 5 "--positions 1 --paths-prefix SpineBase" \
    --rig kinect --fps 5
ntu_frames=$("$BIN" info "$NTU" | awk '/^frames:/ {print $2; exit}')
if [ "$(grid "$(span_us "$NTU")" 30)" != "$ntu_frames" ]; then
    echo "FAIL: the NTU take's grid is not its $ntu_frames frames"
    fail=1
fi
clip ntu_pose "$NTU" "$ntu_frames" 30 "--positions 1"
clip face.arkit "$TMP/face.mocap" "$(grid "$ges_us" 5)" 5 "--faces 52 --face-path Avatar/Body" \
    --fps 5 --face-path Avatar/Body
clip face.mixamo "$TMP/face.mocap" "$(grid "$ges_us" 5)" 5 "--faces 50" --fps 5 --face mixamo
clip reflecta2015.face "$TMP/face.mocap" "$(grid "$ges_us" 5)" 5 \
    "--style reflecta-2015 --faces 50" --anim-style reflecta-2015 --fps 5
clip reflecta2015.kira "$SMALL" "$(grid "$(span_us "$SMALL")" 25)" 25 \
    "--style reflecta-2015 --avatar-root Kira --faces 0" --anim-style reflecta-2015 \
    --avatar-root Kira
clip paths "$GES" "$(grid "$ges_us" 5)" 5 "--positions 1 --paths-prefix Armature/Hips" \
    --fps 5 --paths "$TMP/paths.txt"
if [ -f "$TMP/paths.anim" ]; then
    n=$(sed '/^  m_EditorCurves:/q' "$TMP/paths.anim" | grep -c '^    path: Armature')
    # Hips (rotation and position), Spine, Chest, the arm and the forearm.
    if [ "$n" != 6 ] || ! grep -q '^    path: Armature/Hips/Spine/Chest/L_Shoulder/L Arm$' \
        "$TMP/paths.anim"; then
        echo "FAIL: paths.anim: $n curves on the listed paths, expected 6"
        fail=1
    fi
fi
clip legacy "$GES" "$(grid "$ges_us" 5)" 5 "--legacy --all-keys" --fps 5 --legacy-clip --keys all

# Keyframe reduction (issue 17): Ges01 at its own 30 fps, with every key
# and with the default reduction. The reduced clip is at least
# RF_KEYS_MIN_RATIO times smaller, parses as the real clips do, and its FK, evaluated with
# Unity's Hermite rule by tests/anim_keys_fk.py (numpy, our own reading of
# the YAML), is within 1 mm and 0.5 degrees of the full clip's at every
# frame, from the vector curves and from the editor curves (each component
# evaluated alone, with keys of its own: a subset of the vector curve's,
# whose union they are); keys stay at the edges of the take's two
# dropped-frame gaps.
RF_KEYS_MIN_RATIO=10
PYN=python3
python3 -c "import numpy, yaml" 2>/dev/null || PYN=/usr/bin/python3
if ! "$PYN" -c "import numpy, yaml" 2>/dev/null; then
    echo "note: no python3 with numpy and PyYAML; the reduced clip's FK not checked"
elif "$BIN" convert -q "$GES" "$TMP/ges01.all.anim" --keys all &&
    "$BIN" convert -q "$GES" "$TMP/ges01.reduced.anim" &&
    "$BIN" convert -q "$GES" "$TMP/ges01.rig.bvh" --rig mecanim --units m; then
    all_bytes=$(stat -c %s "$TMP/ges01.all.anim")
    red_bytes=$(stat -c %s "$TMP/ges01.reduced.anim")
    echo "ges01 at 30 fps: --keys all $all_bytes bytes, reduced $red_bytes bytes" \
        "($(awk -v a="$all_bytes" -v b="$red_bytes" 'BEGIN {printf "%.1f", a / b}') x smaller)"
    # Issue 17 asks for 10x.
    if [ $((red_bytes * RF_KEYS_MIN_RATIO)) -gt "$all_bytes" ]; then
        echo "FAIL: the reduced clip is not ${RF_KEYS_MIN_RATIO}x smaller"
        fail=1
    fi
    python3 "$CHECK" "$REAL" "$TMP/ges01.reduced.anim" "$(grid "$ges_us" 30)" 30 --positions 1 ||
        fail=1
    # Flow style only as Unity writes it itself (tests/anim_flow_check.py).
    python3 "$SRC/tests/anim_flow_check.py" "$TMP/ges01.reduced.anim" || fail=1
    gaps=$("$BIN" info --json "$GES" | python3 -c "import json, sys
print(','.join('%.6f:%.6f' % (g['at_s'], g['gap_ms'] / 1e3) for g in json.load(sys.stdin)['gaps']))")
    # A tighter bound holds too, and keeps more keys.
    if ! "$BIN" convert -q "$GES" "$TMP/ges01.tight.anim" --keys reduce:0.2,0.3; then
        echo "FAIL: reflecta convert --keys reduce:0.2,0.3"
        fail=1
    elif [ "$(stat -c %s "$TMP/ges01.tight.anim")" -le "$red_bytes" ]; then
        echo "FAIL: reduce:0.2,0.3 is not larger than the default reduction"
        fail=1
    fi
    "$PYN" "$SRC/tests/anim_keys_fk.py" "$TMP/ges01.all.anim" "$TMP/ges01.rig.bvh" 30 \
        --gaps "$gaps" "$TMP/ges01.reduced.anim" 1 0.5 "$TMP/ges01.tight.anim" 0.3 0.2 || fail=1
else
    echo "FAIL: reflecta convert of Ges01 at 30 fps (--keys all, reduced, the rig's BVH)"
    fail=1
fi
# Foot contacts (issue 17): keys stay on either side of each contact's
# start and end on the curves that pose that foot. Ges02 (shared data)
# stands on the right foot from 0.2 s and lifts the left: its contacts as
# the glTF export lists them, checked on the reduced clip by
# tests/anim_contact_keys.py; and its FK within the bound like Ges01's.
GES02="$SHARED/kinect2_csv/Ges02_balancinghands.csv"
if [ ! -f "$GES02" ]; then
    echo "note: no $GES02; contact keys not checked"
elif ! "$PYN" -c "import numpy, yaml" 2>/dev/null; then
    echo "note: no python3 with numpy and PyYAML; Ges02's reduced clip not checked"
elif "$BIN" convert -q "$GES02" "$TMP/ges02.anim" && "$BIN" convert -q "$GES02" "$TMP/ges02.gltf" &&
    "$BIN" convert -q "$GES02" "$TMP/ges02.all.anim" --keys all &&
    "$BIN" convert -q "$GES02" "$TMP/ges02.rig.bvh" --rig mecanim --units m; then
    python3 "$SRC/tests/anim_contact_keys.py" "$TMP/ges02.anim" "$TMP/ges02.gltf" 30 || fail=1
    "$PYN" "$SRC/tests/anim_keys_fk.py" "$TMP/ges02.all.anim" "$TMP/ges02.rig.bvh" 30 \
        "$TMP/ges02.anim" 1 0.5 || fail=1
else
    echo "FAIL: reflecta convert of Ges02 (.anim, .gltf, --keys all, the rig's BVH)"
    fail=1
fi

if "$BIN" convert -q "$GES" "$TMP/bad.anim" --keys reduce:0 2>"$TMP/bad.err" ||
    ! grep -q "DEG" "$TMP/bad.err" || [ -e "$TMP/bad.anim" ]; then
    echo "FAIL: --keys reduce:0 was not refused with a message naming DEG"
    fail=1
fi

# Two bodies: OUT is body 1, a clip a body beside it.
two="$DATA/two_bodies.skeleton"
two_frames=$(grid "$(span_us "$two")" 30)
clip two "$two" "$two_frames" 30 "--positions 1"
for k in 1 2; do
    if [ -f "$TMP/two.body$k.anim" ]; then
        python3 "$CHECK" "$REAL" "$TMP/two.body$k.anim" "$two_frames" 30 --positions 1 || fail=1
    else
        echo "FAIL: two.body$k.anim was not written"
        fail=1
    fi
done

echo "it_export_anim: $(($(date +%s) - start)) s"
if [ $fail != 0 ]; then
    echo "it_export_anim: FAILED"
    exit 1
fi
echo "it_export_anim: all checks passed"
exit 0
