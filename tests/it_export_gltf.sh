#!/bin/bash
# it_export_gltf.sh - the glTF export against real peers.
#
# Takes: the real Kinect capture Ges01 (positions only) with each rig, the
# NTU fixtures (one body, and two bodies: one skin each), the same capture
# with a synthetic Kinect face (ARKit names by default, Mixamo names with
# --face mixamo), a face-only take, a resampled take (--fps 24), and one
# .gltf with the buffer embedded. Checks, on every file written:
#   - the Khronos glTF validator (npm gltf-validator, pinned in tests/node)
#     reports 0 errors and 0 warnings;
#   - Blender imports it (bpy.ops.import_scene.gltf, one Blender run for all
#     files; tests/blender_gltf_fk.py), and the world heads of the imported
#     armature's bones match, per body, the input's tracked joints after
#     one rigid alignment for the whole take (mean <= 2 cm, p95 <= 5 cm;
#     tests/blender_fk.py check) and our own FK of the file (0.1 mm);
#   - Blender's shape keys are the face's targetNames with the file's
#     weights at every frame;
#   - `assimp info` imports it (exit 0; the file without a mesh, --mesh
#     none, with its raw import: assimp's post-processing refuses any
#     scene without meshes);
#   - the default file's animation data (and the whole file) is smaller
#     than every key by the ratios of issue 17 (blender_gltf_fk.py sizes).
# Exit 77 (skip) only when npm or Blender is absent and nothing failed.
set -u

BIN=${RF_BIN:?RF_BIN not set}
SRC=${RF_SRC:?RF_SRC not set}
DATA=${RF_TEST_DATA:-$SRC/tests/data}
TMP=${RF_TMP:-/tmp}/it_export_gltf
HELPER=$(dirname "$BIN")/tests/test_gltf
PY="$SRC/tests/blender_gltf_fk.py"
FKPY="$SRC/tests/blender_fk.py"
if [ ! -x "$HELPER" ]; then
    echo "skipped: $HELPER (the take helper) is not built"
    exit 77
fi
rm -rf "$TMP"
mkdir -p "$TMP"
fail=0
skipped=0
skipped_blender=0
start=$(date +%s)

# ---- the files ----
# NAME IN REF FORMAT BODIES RIG FPS [convert options]: converts IN to
# NAME.glb (or the extension in NAME) and adds a line to checks.txt; REF is
# the capture its joints are checked against (FORMAT csv or ntu).
: >"$TMP/checks.txt"
export_one() {
    local name=$1 in=$2 ref=$3 fmt=$4 bodies=$5 rig=$6 fps=$7
    shift 7
    local out="$TMP/$name"
    case "$name" in *.gltf | *.glb) ;; *) out="$out.glb" ;; esac
    if ! "$BIN" convert -q "$in" "$out" "$@"; then
        echo "FAIL: reflecta convert $in $out $*"
        fail=1
        return
    fi
    echo "$out $ref $fmt $bodies $rig $fps" >>"$TMP/checks.txt"
}

if ! "$HELPER" --face-take "$DATA/Ges01_wavehand.csv" "$TMP/face.mocap" ||
    ! "$HELPER" --face-synth "$TMP/face_only.mocap" 3; then
    echo "FAIL: making the face takes"
    fail=1
fi
GES="$DATA/Ges01_wavehand.csv"
for rig in mecanim kinect mixamo; do
    export_one "ges01.$rig" "$GES" "$GES" csv 1 "$rig" 30 --rig "$rig"
done
export_one ges01.gltf "$GES" "$GES" csv 1 mecanim 30
export_one ges01.fps24 "$GES" "$GES" csv 1 mecanim 24 --fps 24
export_one ntu_pose "$DATA/ntu_pose.skeleton" "$DATA/ntu_pose.skeleton" ntu 1 mecanim 30
export_one two_bodies "$DATA/two_bodies.skeleton" "$DATA/two_bodies.skeleton" ntu 2 mixamo 30 \
    --rig mixamo
export_one face.arkit "$TMP/face.mocap" "$GES" csv 1 mecanim 30
export_one face.mixamo "$TMP/face.mocap" "$GES" csv 1 mecanim 30 --face mixamo
export_one face_only "$TMP/face_only.mocap" - none 0 - 30
# Keyframe reduction: the same take with every key (the default reduces).
export_one ges01.all "$GES" "$GES" csv 1 mecanim 30 --keys all
export_one ges01.all24 "$GES" "$GES" csv 1 mecanim 24 --fps 24 --keys all
export_one face.arkit.all "$TMP/face.mocap" "$GES" csv 1 mecanim 30 --keys all
# The skeleton and its animation only (the skin kept: an armature in Blender).
export_one ges01.nomesh "$GES" "$GES" csv 1 mecanim 30 --mesh none

# ---- the Khronos validator ----
# shellcheck source=node_lib.sh
. "$SRC/tests/node_lib.sh"
if ! node_peers_ready; then
    echo "note: node or the npm packages of tests/node are missing; the glTF validator not run"
    skipped=1
else
    cat >"$TMP/validate.js" <<'EOF'
// Validates each file; prints every issue; exit 1 on any error or warning.
const fs = require("fs");
const path = require("path");
const validator = require(process.argv[2]);
(async () => {
    let bad = 0;
    for (const f of process.argv.slice(3)) {
        let report;
        try {
            report = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), {
                uri: path.basename(f),
                maxIssues: 200,
                externalResourceFunction: (uri) => Promise.reject("no external resource " + uri),
            });
        } catch (e) {
            console.log("FAIL " + path.basename(f) + ": the validator refused it: " + e);
            bad = 1;
            continue;
        }
        const i = report.issues;
        const ok = i.numErrors === 0 && i.numWarnings === 0;
        console.log((ok ? "ok   " : "FAIL ") + path.basename(f).padEnd(26) + " validator: " +
                    i.numErrors + " errors, " + i.numWarnings + " warnings, " + i.numInfos +
                    " infos, " + i.numHints + " hints");
        for (const m of i.messages)
            if (m.severity <= 1)
                console.log("     " + m.code + " " + (m.pointer || "") + ": " + m.message);
        if (!ok)
            bad = 1;
    }
    process.exit(bad);
})();
EOF
    # shellcheck disable=SC2046
    node "$TMP/validate.js" "$NODE_MODULES/gltf-validator" \
        $(awk '{print $1}' "$TMP/checks.txt") || fail=1
fi

# ---- Blender ----
if ! command -v blender >/dev/null 2>&1; then
    echo "note: blender not installed; import and FK not checked"
    skipped=1
    skipped_blender=1
else
    : >"$TMP/jobs.txt"
    while read -r out in fmt bodies rig fps; do
        echo "$out ${out%.*} $fps" >>"$TMP/jobs.txt"
    done <"$TMP/checks.txt"
    blender -b --factory-startup --python "$PY" -- dump "$TMP/jobs.txt" >"$TMP/blender.log" 2>&1
    if grep -q "^Error\|Traceback" "$TMP/blender.log"; then
        echo "FAIL: Blender reported errors (see $TMP/blender.log)"
        grep -m5 "Error\|rror:" "$TMP/blender.log"
        fail=1
    fi
    echo "FK of the imported armatures against the input (one rigid alignment a take):"
    while read -r out in fmt bodies rig fps; do
        if ! grep -q "^dumped $out:" "$TMP/blender.log"; then
            echo "FAIL: Blender did not import $(basename "$out")"
            fail=1
            continue
        fi
        prefix=${out%.*}
        for ((k = 1; k <= bodies; k++)); do
            bl="$prefix.body$k.bl"
            if [ ! -s "$bl" ]; then
                echo "FAIL: no armature Body$k in Blender's import of $(basename "$out")"
                fail=1
                continue
            fi
            python3 "$PY" fk "$out" "$bl" "$prefix.body$k.ours" "$fps" || fail=1
            printf '%-18s ' "$(basename "$out")"
            python3 "$FKPY" check "$in" "$fmt" $((k - 1)) "$rig" "$fps" "$bl" \
                "$prefix.body$k.ours" || fail=1
        done
        case "$out" in
        *face*)
            python3 "$PY" shapes "$out" "$prefix.shapes" "$fps" 1e-3 || fail=1
            ;;
        esac
    done <"$TMP/checks.txt"
fi

# ---- keyframe reduction: Blender's FK of the reduced files vs every key ----
if [ "$skipped_blender" = 0 ]; then
    for pair in "ges01.mecanim ges01.all" "ges01.fps24 ges01.all24"; do
        set -- $pair
        if [ -s "$TMP/$1.body1.bl" ] && [ -s "$TMP/$2.body1.bl" ]; then
            # issue 17's bound is 1 mm and 0.5 degrees; the LINEAR reducer
            # aims at 0.88 of it, so Blender must pose within 0.9.
            python3 "$PY" keys "$TMP/$2.body1.bl" "$TMP/$1.body1.bl" 0.9 0.45 || fail=1
        else
            echo "FAIL: no Blender dump of $1 and $2"
            fail=1
        fi
    done
    # The face's weights, reduced on one key set for every target: Blender's
    # shape-key values of the reduced file within 0.5 of 0..100 (0.005) of
    # the weights of every key, with fewer keys.
    if [ -s "$TMP/face.arkit.shapes" ]; then
        python3 "$PY" shapes "$TMP/face.arkit.all.glb" "$TMP/face.arkit.shapes" 30 0.005 || fail=1
        python3 "$PY" weightkeys "$TMP/face.arkit.glb" "$TMP/face.arkit.all.glb" || fail=1
    else
        echo "FAIL: no Blender dump of face.arkit's shape keys"
        fail=1
    fi
    # --mesh none: Blender's armature moves as the default file's.
    if [ -s "$TMP/ges01.nomesh.body1.bl" ]; then
        python3 "$PY" keys "$TMP/ges01.all.body1.bl" "$TMP/ges01.nomesh.body1.bl" 0.9 0.45 ||
            fail=1
    else
        echo "FAIL: no Blender dump of ges01.nomesh"
        fail=1
    fi
fi
# Issue 17's sizes: the default file's animation data (normalized SHORT
# rotations, each channel's own keys or, keyed at most frames, the times
# of every frame shared, constant channels as one key or none) at least
# RF_GLTF_MIN_ANIM_RATIO times smaller than every key in
# floats (the writer before the issue: 128,128 bytes for Ges01), and the
# whole file smaller than --keys all's; --mesh none leaves the mannequin
# out (issue 17 asks for 10x; the mesh alone is 2.5 times that budget).
RF_GLTF_MIN_ANIM_RATIO=6.0
if [ -f "$TMP/ges01.mecanim.glb" ] && [ -f "$TMP/ges01.all.glb" ] &&
    [ -f "$TMP/ges01.nomesh.glb" ]; then
    python3 "$PY" sizes "$TMP/ges01.mecanim.glb" "$TMP/ges01.all.glb" "$RF_GLTF_MIN_ANIM_RATIO" 1.4 ||
        fail=1
    python3 "$PY" sizes "$TMP/ges01.nomesh.glb" "$TMP/ges01.all.glb" "$RF_GLTF_MIN_ANIM_RATIO" 3 ||
        fail=1
fi
# The face's weights as normalized UNSIGNED_BYTEs (or SHORTs), one key set
# for every target: the face take's animation data 6.9x smaller than every
# key in floats (5.4x with float weights).
if [ -f "$TMP/face.arkit.glb" ] && [ -f "$TMP/face.arkit.all.glb" ]; then
    python3 "$PY" sizes "$TMP/face.arkit.glb" "$TMP/face.arkit.all.glb" 6.5 1.3 || fail=1
fi

# ---- assimp ----
if command -v assimp >/dev/null 2>&1; then
    bad=0
    n=0
    while read -r out rest; do
        n=$((n + 1))
        # A file without meshes: assimp's post-processing stops at "No
        # materials remaining" (RemoveRedundantMaterials) on any such
        # scene; its raw import must read the joints and the animation.
        raw=
        case "$out" in *nomesh*) raw=-r ;; esac
        if ! assimp info "$out" $raw >"$TMP/assimp.log" 2>&1 ||
            { [ -n "$raw" ] && ! grep -Eq "^Animation Channels: +[1-9]" "$TMP/assimp.log"; }; then
            echo "FAIL: assimp info $raw $(basename "$out")"
            tail -3 "$TMP/assimp.log"
            bad=1
        fi
    done <"$TMP/checks.txt"
    [ $bad = 0 ] && echo "ok   assimp info imports all $n files"
    fail=$((fail | bad))
else
    echo "note: assimp not installed; not checked"
    skipped=1
fi

echo "it_export_gltf: $(($(date +%s) - start)) s"
if [ $fail != 0 ]; then
    echo "it_export_gltf: FAILED"
    exit 1
fi
if [ $skipped != 0 ]; then
    echo "it_export_gltf: passed, but a peer is missing (skipped)"
    exit 77
fi
echo "it_export_gltf: all checks passed"
exit 0
