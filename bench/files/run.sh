#!/usr/bin/env bash
# shellcheck disable=SC2086 # the take lines split into words on purpose
# bench/files/run.sh BUILD_DIR - issue 17's file sizes: the glTF (.glb)
# and Unity .anim exports of real and synthetic takes, written by the
# build under test and by the baseline (RF_BENCH_BASE, default
# /work/base/build/reflecta: the code as the issue was filed), byte for
# byte by part (gltf_parts.py: JSON, mesh and skin, the animation data's
# time inputs, rotations, translations and morph weights). With Blender
# installed (and RF_BENCH_BLENDER not 0) also the FK of each default
# .glb through Blender's importer against the same take's --keys all.
# Writes bench/files/RESULTS.md. Sizes do not depend on the machine's load.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
cli=$build/reflecta
base=${RF_BENCH_BASE:-/work/base/build/reflecta}
shared=${RF_SHARED_DATA:-$root/../shared/data}
results=$here/RESULTS.md
py=$root/tests/blender_gltf_fk.py
[ -x "$cli" ] || { echo "files bench: $cli not built" >&2; exit 1; }
[ -x "$base" ] || { echo "files bench: no baseline $base (RF_BENCH_BASE): skipped" >&2; exit 0; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The takes: NAME INPUT FPS (Blender's frame rate for the FK check) and
# convert's options.
ges=$root/tests/data/Ges01_wavehand.csv
takes=("ges01 $ges 30" "ges01_kinect $ges 30 --rig kinect" "ges01_mixamo $ges 30 --rig mixamo")
echo "files bench: recording the demo's 10 s synthetic take"
if "$cli" serve --source synthetic --listen "unix:$work/s.sock" --record "$work/demo10.mocap" \
    --duration 10 -q && [ -s "$work/demo10.mocap" ]; then
    takes+=("demo10 $work/demo10.mocap 30")
fi
[ -f "$shared/bvh/cmu_01_01.bvh" ] && takes+=("cmu_01_01 $shared/bvh/cmu_01_01.bvh 120")

: >"$work/jobs.txt"
for t in "${takes[@]}"; do
    set -- $t
    "$base" convert -q "$2" "$work/$1.base.glb" "${@:4}"
    "$cli" convert -q "$2" "$work/$1.glb" "${@:4}"
    "$cli" convert -q "$2" "$work/$1.nomesh.glb" --mesh none "${@:4}"
    "$cli" convert -q "$2" "$work/$1.all.glb" --keys all "${@:4}"
    echo "$work/$1.glb $work/$1 $3" >>"$work/jobs.txt"
    echo "$work/$1.all.glb $work/$1.all $3" >>"$work/jobs.txt"
done
"$base" convert -q "$ges" "$work/ges01.base.anim"
"$cli" convert -q "$ges" "$work/ges01.anim"

fk=
if [ "${RF_BENCH_BLENDER:-1}" != 0 ] && command -v blender >/dev/null 2>&1; then
    echo "files bench: Blender imports the default and --keys all files"
    blender -b --factory-startup --python "$py" -- dump "$work/jobs.txt" >"$work/blender.log" 2>&1 || true
    fk=1
fi

{
    echo "# bench/files: issue 17's export sizes"
    echo
    rev=$(git -C "$root" rev-parse --short HEAD)
    [ -z "$(git -C "$root" status --porcelain --untracked-files=no -- . ':!bench/files/RESULTS.md')" ] ||
        rev="$rev (with changes)"
    echo "\`bash bench/files/run.sh BUILD\` at $rev against"
    echo "the baseline \`$base\` (the code as issue 17 was filed). Bytes; \"anim\" is"
    echo "the animation data (the binary of every accessor an animation sampler uses, each"
    echo "once): times + rotation + translation + weights; \"other\" the mesh, skin and"
    echo "padding; \"keys\" the entries of the time accessors. Sizes do not depend on load."
    echo "README.md says what they show."
    echo
    echo "| take | file | bytes | JSON | other | anim | times | rotation | translation | weights | channels | keys | anim vs baseline | file vs baseline |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    for t in "${takes[@]}"; do
        set -- $t
        python3 - "$here/gltf_parts.py" "$1" "$work" <<'PYEOF'
import importlib.util, sys
spec = importlib.util.spec_from_file_location("gp", sys.argv[1])
gp = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gp)
name, work = sys.argv[2], sys.argv[3]
b = gp.parts("%s/%s.base.glb" % (work, name))
for tag, label in (("base", "baseline (default)"), ("", "default"), ("nomesh", "--mesh none"),
                   ("all", "--keys all")):
    p = gp.parts("%s/%s%s.glb" % (work, name, "." + tag if tag else ""))
    ratio = "%.1fx | %.1fx" % (b["anim"] / p["anim"], b["file"] / p["file"]) if tag != "base" \
        else "1 | 1"
    print("| %s | %s | " % (name, label) + " | ".join(str(p[f]) for f in gp.FIELDS) +
          " | " + ratio + " |")
PYEOF
    done
    echo
    b=$(stat -c %s "$work/ges01.base.anim")
    n=$(stat -c %s "$work/ges01.anim")
    echo "Unity .anim of Ges01 (default options): baseline $b bytes, now $n bytes:" \
        "$(python3 -c "print('%.1f' % ($b / $n))")x smaller."
    if [ -n "$fk" ]; then
        echo
        echo "FK of the default .glb through Blender's glTF importer against the same take's"
        echo "\`--keys all\` at every frame (issue 17's bound: 1 mm, 0.5 degrees):"
        echo
        for t in "${takes[@]}"; do
            set -- $t
            echo "- $1: $(python3 "$py" keys "$work/$1.all.body1.bl" "$work/$1.body1.bl" 1 0.5 |
                sed 's/^ok   //; s/^FAIL/FAIL/; s/ \{2,\}/ /g')"
        done
    fi
} >"$results"
cat "$results"
