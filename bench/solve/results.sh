#!/usr/bin/env bash
# bench/solve/results.sh BUILD_DIR [BASE_BIN] - issue 13's measurements,
# written to bench/solve/RESULTS.md (see README.md):
#   - error against the capture (FK of the `--rig kinect` BVH vs the captured
#     Tracked joints, one similarity alignment a take), per take and per
#     joint, solve alone (--filter none) and default export, on every shared
#     capture and fixture;
#   - true error on synthetic-truth takes (solve_truth: CMU BVH truth, or the
#     procedural motion without ../shared; cameras at 0, 45, 90 degrees,
#     seated-like, two people);
#   - feet: skate and floor penetration of the default export;
#   - cost per frame (bench_solve), live and whole take.
# Each with BASE_BIN (default /work/base/build/reflecta: the code at the
# session's start, "today's solve") beside BUILD_DIR/reflecta when it exists.
#   BUILD_DIR  a CMake build dir with reflecta, bench/solve_truth, bench/solve_score,
#              bench/bench_solve
# Environment: RF_SHARED_DATA (default ../shared/data beside the repository),
# RF_RESULTS (default bench/solve/RESULTS.md), RF_BENCH_REPS (bench_solve passes, 20).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
base=${2:-/work/base/build/reflecta}
data=${RF_SHARED_DATA:-$root/../shared/data}
out=${RF_RESULTS:-$here/RESULTS.md}
now=$build/reflecta
truth=$build/bench/solve_truth
score=$build/bench/solve_score
for x in "$now" "$truth" "$score"; do
    [ -x "$x" ] || { echo "solve results: $x not built" >&2; exit 1; }
done
have_base=1
[ -x "$base" ] || { have_base=0; echo "solve results: no baseline $base; current only" >&2; }
load_start=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)
work=$(mktemp -d "${TMPDIR:-/tmp}/solve_results.XXXXXX")
trap 'rm -rf "$work"' EXIT

# ---- inputs ----
captures=()
if [ -d "$data/kinect2_csv" ]; then
    for f in "$data"/kinect2_csv/*.csv; do captures+=("$f"); done
fi
fixtures=("$root/tests/data/Ges01_wavehand.csv" "$root/tests/data/Ges06_chickenwing.csv"
    "$root/tests/data/kinect_small.csv"
    "$root/tests/data/ntu_pose.skeleton" "$root/tests/data/one_body.skeleton"
    "$root/tests/data/two_bodies.skeleton")
noise=()
if [ ${#captures[@]} -gt 0 ]; then
    for f in "${captures[@]}"; do noise+=(--noise "$f"); done
else
    noise=(--noise "$root/tests/data/Ges01_wavehand.csv")
fi
motions=()
if [ -f "$data/bvh/cmu_01_01.bvh" ]; then
    motions+=("$data/bvh/cmu_01_01.bvh")
    [ -f "$data/bvh/cmu_02_01_crlf.bvh" ] && motions+=("$data/bvh/cmu_02_01_crlf.bvh")
fi
"$truth" motion "$work/procedural.bvh"
motions+=("$work/procedural.bvh")

# The synthetic takes: NAME BVH VIEW VARIANT.
syn=()
for m in "${motions[@]}"; do
    stem=$(basename "$m" .bvh)
    for v in 0 45 90; do syn+=("$stem.v$v $m $v stand"); done
done
syn+=("$(basename "${motions[0]}" .bvh).seated.v0 ${motions[0]} 0 seated")
syn+=("$(basename "${motions[0]}" .bvh).seated.v45 ${motions[0]} 45 seated")
syn+=("$(basename "${motions[0]}" .bvh).two.v45 ${motions[0]} 45 two")
syn+=("$(basename "${motions[0]}" .bvh).two.v0 ${motions[0]} 0 two")
for s in "${syn[@]}"; do
    read -r name bvh view variant <<<"$s"
    "$truth" make "$bvh" "$work/$name.mocap" "$work/$name.truth.mocap" --view "$view" \
        --variant "$variant" "${noise[@]}" 2>>"$work/truth.log"
done

# ---- exports and scores ----
# run BIN TAG IN NAME FILTER -> writes $work/NAME.TAG.bvh (and .bodyK.bvh)
run() {
    local bin=$1 tag=$2 in=$3 name=$4 filter=$5
    local args=(convert -q "$in" "$work/$name.$tag.bvh" --rig kinect)
    [ "$filter" = none ] && args+=(--filter none)
    "$bin" "${args[@]}" 2>>"$work/convert.log" || echo "solve results: $bin convert $in failed" >&2
}
# bodies NAME TAG: the BVH files of each body, in order.
bodies() {
    if [ -f "$work/$1.$2.body1.bvh" ]; then
        local k=1
        while [ -f "$work/$1.$2.body$k.bvh" ]; do echo "$work/$1.$2.body$k.bvh"; k=$((k + 1)); done
    else
        echo "$work/$1.$2.bvh"
    fi
}
# get FILE KEY
get() { sed -n "s/^$2=//p" "$1"; }
bins=(now)
[ $have_base = 1 ] && bins+=(base)
binof() { [ "$1" = now ] && echo "$now" || echo "$base"; }

# score_set NAME REF [SUFFIX]: rows "NAME body K TAG mean p95" for every bin x
# filter; each score goes to the BVH's name + SUFFIX (default .score).
score_set() {
    local name=$1 ref=$2 suf=${3:-.score} b f
    for b in "${bins[@]}"; do
        for flt in none default; do
            local tag=$b.$flt k=0
            for f in $(bodies "$name" "$tag"); do
                [ -f "$f" ] || continue
                if "$score" "$f" "$ref" --body $k >"$f$suf" 2>>"$work/score.log"; then
                    echo "$name $((k + 1)) $tag $(get "$f$suf" mean_cm) $(get "$f$suf" p95_cm)"
                fi
                k=$((k + 1))
            done
        done
    done
}

# plain_set NAME TAKE REF [SUFFIX]: rows "NAME body K plain mean p95": issue 13's
# plain fit of TAKE (solve_score --plain: free joints, median bone lengths)
# scored as the exports are, one per body of now.none.
plain_set() {
    local name=$1 in=$2 ref=$3 suf=${4:-.score} k=0 f
    for f in $(bodies "$name" now.none); do
        [ -f "$f" ] || continue
        if "$score" --plain "$in" "$ref" --body $k >"$work/$name.plain$((k + 1))$suf" 2>>"$work/score.log"; then
            echo "$name $((k + 1)) plain $(get "$work/$name.plain$((k + 1))$suf" mean_cm) $(get "$work/$name.plain$((k + 1))$suf" p95_cm)"
        fi
        k=$((k + 1))
    done
}

# nolock_set NAME TAKE REF [SUFFIX]: rows "NAME body K nolock mean p95": the
# solve alone (now) without the foot lock (on by default): the lock's share.
nolock_set() {
    local name=$1 in=$2 ref=$3 suf=${4:-.score} k=0 g
    "$now" convert -q "$in" "$work/$name.nolock0.bvh" --rig kinect --filter none --no-foot-lock \
        2>>"$work/convert.log" || echo "solve results: convert --no-foot-lock $in failed" >&2
    for g in $(bodies "$name" nolock0); do
        [ -f "$g" ] && "$score" "$g" "$ref" --body $k >"$g$suf" 2>>"$work/score.log" &&
            echo "$name $((k + 1)) nolock $(get "$g$suf" mean_cm) $(get "$g$suf" p95_cm)"
        k=$((k + 1))
    done
}

echo "solve results: ${#captures[@]} captures, ${#fixtures[@]} fixtures, ${#syn[@]} synthetic takes" >&2
: >"$work/capture.rows"
for f in "${captures[@]}" "${fixtures[@]}"; do
    name=$(basename "$f")
    name=${name%.*}
    case "$f" in "$root"/tests/data/*) name="fixture:$name" ;; esac
    for b in "${bins[@]}"; do
        run "$(binof "$b")" "$b.none" "$f" "$name" none
        run "$(binof "$b")" "$b.default" "$f" "$name" default
    done
    score_set "$name" "$f" >>"$work/capture.rows"
    plain_set "$name" "$f" "$f" >>"$work/capture.rows"
    nolock_set "$name" "$f" "$f" >>"$work/capture.rows"
done
: >"$work/syn.rows"
: >"$work/syncap.rows"
: >"$work/states.rows"
: >"$work/nolock.rows"
for s in "${syn[@]}"; do
    read -r name bvh view variant <<<"$s"
    for b in "${bins[@]}"; do
        run "$(binof "$b")" "$b.none" "$work/$name.mocap" "$name" none
        run "$(binof "$b")" "$b.default" "$work/$name.mocap" "$name" default
    done
    score_set "$name" "$work/$name.truth.mocap" >>"$work/syn.rows"
    # The judge's measure: against the noisy take's Tracked joints, as for
    # the shared captures (the issue's unseen-take figures).
    score_set "$name" "$work/$name.mocap" .cap >>"$work/syncap.rows"
    plain_set "$name" "$work/$name.mocap" "$work/$name.mocap" .cap >>"$work/syncap.rows"
    nolock_set "$name" "$work/$name.mocap" "$work/$name.mocap" .cap >>"$work/syncap.rows"
    # The foot lock's share (footlock.c, on by default): now, without it.
    "$now" convert -q "$work/$name.mocap" "$work/$name.nolock.bvh" --rig kinect --no-foot-lock \
        2>>"$work/convert.log" || echo "solve results: convert --no-foot-lock $name failed" >&2
    k=0
    for f in $(bodies "$name" nolock); do
        [ -f "$f" ] || continue
        "$score" "$f" "$work/$name.truth.mocap" --body $k >"$f.score" 2>>"$work/score.log" &&
            echo "$name $((k + 1)) $(get "$f.score" mean_cm)" >>"$work/nolock.rows"
        k=$((k + 1))
    done
    # Where the error is: by each joint's state in the noisy take.
    for b in "${bins[@]}"; do
        k=0
        for f in $(bodies "$name" "$b.none"); do
            [ -f "$f" ] || continue
            "$score" "$f" "$work/$name.truth.mocap" --body $k --take "$work/$name.mocap" \
                >"$f.states" 2>>"$work/score.log" &&
                awk -v n="$name" -v k=$((k + 1)) -v t="$b" '$1 == "state" {v[$2] = sprintf("%.2f / %.2f", $3, $4); c[$2] = $5; s += $5}
                    END {printf "%s %s %s", n, k, t; for (i = 0; i < 3; i++) { st = i == 0 ? "tracked" : i == 1 ? "inferred" : "lost"
                        printf "|%s (%.0f%%)", (st in v) ? v[st] : "n/a", s ? 100 * c[st] / s : 0 } print ""}' "$f.states" >>"$work/states.rows"
            k=$((k + 1))
        done
    done
done

# ---- tables ----
# table ROWS: NAME body mean/p95 for base none, base default, now none, now default
table() {
    awk -v have_base=$have_base -v kind="$2" '
    { key = $1 " " $2; if (!(key in seen)) { seen[key] = 1; order[n++] = key }
      m[key, $3] = $4; p[key, $3] = $5 }
    function cell(k, t) { return ((k, t) in m) ? sprintf("%.2f / %.2f", m[k, t], p[k, t]) : "n/a" }
    END {
      if (kind == "capture") {
        tn = 1.2; tpn = 4.2; td = 1.4; tpd = 4.5
      } else { tn = 1.6; tpn = 5.2; td = 2.0; tpd = 5.5 }
      sm = kind == "capture" ? "smoother adds (now, mean; at most 3 mm)" : kind == "syncap" ? "smoother adds (now, mean)" : "smoother (now, mean; must lower it)"
      pl = kind != "syn"; nl = kind != "syn"
      printf "| take | body | today: solve alone | today: default export | now: solve alone | now: default export |%s%s now vs today (default, mean) | %s | targets (alone %.1f/%.1f, default %.1f/%.1f) |\n", nl ? " now: alone, `--no-foot-lock` |" : "", pl ? " plain fit | alone - plain (mean) |" : "", sm, tn, tpn, td, tpd
      print "|---|---:|---:|---:|---:|---:|" (nl ? "---:|" : "") (pl ? "---:|---:|" : "") "---:|---:|---|"
      for (i = 0; i < n; i++) {
        k = order[i]; split(k, a, " ")
        d = ((k, "now.default") in m && (k, "base.default") in m) ? m[k, "now.default"] - m[k, "base.default"] : 0
        verdict = ((k, "base.default") in m) ? (d < 0 ? sprintf("better (%+.2f)", d) : sprintf("**not better** (%+.2f)", d)) : "n/a"
        e = 10 * (m[k, "now.default"] - m[k, "now.none"])
        bad = kind == "capture" ? e > 3.0 : kind == "syncap" ? 0 : e > 0
        eff = sprintf("%s%+.1f mm%s", bad ? "**" : "", e, bad ? "**" : "")
        ok1 = m[k, "now.none"] <= tn && p[k, "now.none"] <= tpn ? "alone ok" : "alone **over**"
        ok2 = m[k, "now.default"] <= td && p[k, "now.default"] <= tpd ? "default ok" : "default **over**"
        pc = !pl ? "" : ((k, "plain") in m) ? sprintf(" %s | %+.2f |", cell(k, "plain"), m[k, "now.none"] - m[k, "plain"]) : " n/a | n/a |"
        nc = nl ? sprintf(" %s |", cell(k, "nolock")) : ""
        printf "| %s | %s | %s | %s | %s | %s |%s%s %s | %s | %s, %s |\n", a[1], a[2], cell(k, "base.none"), cell(k, "base.default"), cell(k, "now.none"), cell(k, "now.default"), nc, pc, verdict, eff, ok1, ok2
      }
    }' "$1"
}

# perjoint NAMES... : per-joint mean (cm) of now.TAG for the named takes.
perjoint() {
    local tag=$1
    shift
    local files=()
    for n in "$@"; do
        if [ "$tag" = plain ]; then files+=("$work/$n.plain1.score"); else files+=("$work/$n.$tag.bvh.score"); fi
    done
    {
        printf "| joint |"
        for n in "$@"; do printf " %s |" "$n"; done
        printf "\n|---|"
        for n in "$@"; do printf -- "---:|"; done
        printf "\n"
        for j in SpineBase SpineMid Neck Head ShoulderLeft ElbowLeft WristLeft HandLeft \
            ShoulderRight ElbowRight WristRight HandRight HipLeft KneeLeft AnkleLeft FootLeft \
            HipRight KneeRight AnkleRight FootRight SpineShoulder HandTipLeft ThumbLeft \
            HandTipRight ThumbRight; do
            printf "| %s |" "$j"
            for f in "${files[@]}"; do
                v=$([ -f "$f" ] && awk -v j="$j" '$1 == "joint" && $2 == j {printf "%.2f", $3}' "$f")
                printf " %s |" "${v:-n/a}"
            done
            printf "\n"
        done
    }
}

feet() {
    echo "| take | today: skate (cm/s) | today: penetration (mm) | today: lift (mm) | now: skate (cm/s) | now: penetration (mm) | now: lift (mm) | contact share |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:|"
    for f in "${captures[@]}"; do
        local n
        n=$(basename "$f" .csv)
        local a="$work/$n.base.default.bvh.score" b="$work/$n.now.default.bvh.score"
        if ! grep -q '^skate_cms=' "$b" 2>/dev/null; then
            echo "| $n | n/a | n/a | n/a | n/a | n/a | n/a | n/a (no floor or no contact detected) |"
            continue
        fi
        local was
        for was in skate_cms penetration_mm lift_mm; do
            printf -v "today_$was" "%s" "$([ -f "$a" ] && get "$a" $was || echo n/a)"
        done
        printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n" "$n" \
            "$today_skate_cms" "$today_penetration_mm" "$today_lift_mm" \
            "$(get "$b" skate_cms)" "$(get "$b" penetration_mm)" "$(get "$b" lift_mm)" \
            "$(get "$b" contact_share)"
    done
}

# live: the live path (solve_score --live: the causal chain, rf_solve_live_update and the
# live foot lock, as VMC out runs them) beside the whole-take default export, on the
# shared captures and the synthetic takes (body 1). ROWS: "NAME INPUT REFERENCE".
live() {
    echo "| take | whole take: default export | live (\`live\` chain) | live, \`--filter none\` | live - whole (mean) | live skate (cm/s) | live penetration (mm) | whole skate / penetration |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:|"
    while read -r n in ref; do
        local w="$work/$n.now.default.bvh.score" l="$work/$n.live.score" z="$work/$n.live0.score"
        [ -f "$w" ] || w="$work/$n.now.default.body1.bvh.score"
        "$score" --live "$in" "$ref" >"$l" 2>>"$work/score.log" || continue
        "$score" --live --filter none "$in" "$ref" >"$z" 2>>"$work/score.log" || continue
        local wm wp
        wm=$([ -f "$w" ] && get "$w" mean_cm || echo n/a)
        wp=$([ -f "$w" ] && get "$w" p95_cm || echo n/a)
        printf "| %s | %s / %s | %.2f / %.2f | %.2f / %.2f | %s | %s | %s | %s / %s |\n" "$n" \
            "$wm" "$wp" "$(get "$l" mean_cm)" "$(get "$l" p95_cm)" "$(get "$z" mean_cm)" \
            "$(get "$z" p95_cm)" \
            "$(awk -v a="$(get "$l" mean_cm)" -v b="$wm" 'BEGIN { if (b == "n/a") print "n/a"; else printf "%+.2f", a - b }')" \
            "$(get "$l" skate_cms)" "$(get "$l" penetration_mm)" \
            "$([ -f "$w" ] && get "$w" skate_cms)" "$([ -f "$w" ] && get "$w" penetration_mm)"
    done
}

cost=""
if [ -x "$build/bench/bench_solve" ]; then
    cost=$("$build/bench/bench_solve" "$root/tests/data/Ges01_wavehand.csv" --reps "${RF_BENCH_REPS:-20}" 2>&1 || true)
fi
cget() { echo "$cost" | sed -n "s/^$1=//p"; }
us() { awk -v n="$(cget "$1")" 'BEGIN {if (n == "") print "n/a"; else printf "%.1f", n / 1000}'; }

# states: solve alone, mean / p95 cm by the joint's state, today and now.
states() {
    echo "| take | body | today: tracked | today: inferred | today: lost | now: tracked | now: inferred | now: lost |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:|"
    awk '{ split($0, c, "|"); split(c[1], h, " "); key = h[1] " " h[2]
           if (!(key in seen)) { seen[key] = 1; order[n++] = key }
           row[key, h[3]] = c[2] " | " c[3] " | " c[4] }
        END { for (i = 0; i < n; i++) { k = order[i]; split(k, a, " ")
              b = ((k, "base") in row) ? row[k, "base"] : "n/a | n/a | n/a"
              printf "| %s | %s | %s | %s |\n", a[1], a[2], b, row[k, "now"] } }' "$work/states.rows"
}

# nolock: the default export's true error with and without the foot lock.
nolock() {
    echo "| take | body | today: default export | now: default export | now: default, \`--no-foot-lock\` | the lock adds (mm) |"
    echo "|---|---:|---:|---:|---:|---:|"
    awk 'FNR == NR { if ($3 == "base.default") b[$1 " " $2] = $4; if ($3 == "now.default") d[$1 " " $2] = $4; next }
        { k = $1 " " $2; printf "| %s | %s | %s | %s | %.2f | %+.1f |\n", $1, $2, (k in b) ? sprintf("%.2f", b[k]) : "n/a",
            (k in d) ? sprintf("%.2f", d[k]) : "n/a", $3, (k in d) ? 10 * (d[k] - $3) : 0 }' "$work/syn.rows" "$work/nolock.rows"
}

cap_names=()
for f in "${captures[@]}"; do cap_names+=("$(basename "$f" .csv)"); done
side=()
for s in "${syn[@]}"; do
    read -r name bvh view variant <<<"$s"
    [ "$variant" = stand ] && [ "$view" != 0 ] && side+=("$name")
done
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo 2>/dev/null | head -1)
btype=$(sed -n 's/^CMAKE_BUILD_TYPE:[^=]*=//p' "$build/CMakeCache.txt" 2>/dev/null | head -1)
commit=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)

{
    cat <<MD
# Solve fidelity results (issue 13)

Produced by \`bench/solve/results.sh\` (see README.md). Do not edit by hand: run it again.

- date: $(date -u '+%Y-%m-%d %H:%M UTC'); code: \`$commit\`; build: \`$build\` ($btype)
- machine: ${cpu:-unknown CPU}, $(nproc) CPUs, $(uname -sr); load average (1, 5, 15 min)
  $load_start at the start, $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown) at the end (timings under load
  count waits for a core: rerun idle with \`bash bench/solve/results.sh build/rel\`)
- "today" is \`$base\` (the code at the session's start)$([ $have_base = 1 ] || echo ": not available, so not shown")
- measure: our FK of the \`--rig kinect\` BVH (\`rf_bvh_fk\`, equal to Blender's import within
  0.02 mm) against the reference's joints after one similarity alignment a take;
  "solve alone" is \`--filter none\`, "default export" the offline smoother. Cells are
  mean / p95 in cm.

## Error against the capture (Tracked joints)

Issue targets: solve alone at most 1.2 cm mean and 4.2 cm p95, default export 1.4 / 4.5 on
each shared capture. Fixtures (tests/data) are small and partly synthetic; shown for
completeness.

$(table "$work/capture.rows" capture)

Per joint, mean cm, now, solve alone:

$(perjoint now.none "${cap_names[@]}")

Per joint, mean cm, now, default export:

$(perjoint now.default "${cap_names[@]}")

Per joint, mean cm, issue 13's plain fit (\`solve_score --plain\`: free joints on the Kinect
tree at each take's median bone lengths, fitted per frame to the Tracked joints by alternating
projections; no rig, no rigid pelvis or shoulder girdle, no foot lock): what constant bone
lengths alone cost, against the solve alone above:

$(perjoint plain "${cap_names[@]}")

## True error on synthetic-truth takes

\`solve_truth\` (README.md): $(for m in "${motions[@]}"; do printf '`%s` ' "$(basename "$m")"; done)seen from
0, 45 and 90 degrees, seated-like and two performers; noise and bone-length variation measured
on $([ ${#captures[@]} -gt 0 ] && echo "the ${#captures[@]} shared captures" || echo "the vendored Ges01 capture"), self-occlusion stated.
Every joint of the truth counts, hidden ones included. \`procedural\` is solve_truth's own motion.
Issue target: the side views (45, 90) at most 2 cm mean for the default export, and better
than today's solve on every take. The "targets" column applies the unseen-take figures of the
issue (1.6 / 5.2 alone, 2.0 / 5.5 default) to every synthetic take.

$(table "$work/syn.rows" syn)

The same exports measured as the issue measures takes we do not have (its unseen-take
figures: solve alone at most 1.6 cm mean and 5.2 cm p95, default export 2.0 / 5.5, on each
take): against the noisy take's Tracked joints, as the shared captures above (same
alignment and score), not against the truth. It cannot see the error at hidden joints,
which the true error above counts.

$(table "$work/syncap.rows" syncap)

What the generator reported:

\`\`\`
$(sed "s|$work/||g" "$work/truth.log")
\`\`\`

Where the error is: solve alone, mean / p95 cm by each joint's state in the noisy take
(tracked; inferred: hidden by the body or an inferred episode, displaced; lost: NotTracked or
the frame dropped), with the share of the samples (\`solve_score --take\`):

$(states)

The foot lock (footlock.c, on by default since the exports were grounded) and the true error,
mean cm (both "today" columns had no lock):

$(nolock)

Per joint, mean cm, now, default export, side views:

$(perjoint now.default "${side[@]}")

## Feet (default export, shared captures)

During the contacts Reflecta detects in the capture (its floor and \`rf_ground_contacts\`, the
detector every export uses; the same contacts for both columns): skate is the mean horizontal
speed of the export's Foot joint, penetration its mean depth below the floor, lift how much
higher above the floor it is than the captured Foot joint (a foot that floats where the
capture's stands). Issue targets: skate at most 1 cm/s, penetration at most 5 mm.

$(feet)

## Live (VMC out, \`LiveSolver\`): the live solve and the live foot lock

\`solve_score --live\` (README.md): the take through the causal \`live\` chain (as \`serve\`
runs it; \`--filter none\`: the solve alone), \`rf_solve_live_update\` onto the kinect rig and
the live foot lock, one frame at a time, scored as the exports are (mean / p95 cm; feet during
the whole-take detector's contacts). Issue target: the same feet figures as the whole take, the
error within 0.3 cm of it.

$(for f in "${captures[@]}"; do echo "$(basename "$f" .csv) $f $f"; done | live)

Synthetic takes (true error, body 1):

$(for s in "${syn[@]}"; do read -r name bvh view variant <<<"$s"; echo "$name $work/$name.mocap $work/$name.truth.mocap"; done | live)

## Cost per frame (bench_solve, \`tests/data/Ges01_wavehand.csv\`)

| path | µs per frame |
|---|---:|
| live solver (\`rf_solve_live_update\`) | $(us live_ns) |
| one-frame take per frame (baseline) | $(us single_ns) |
| whole take (\`rf_solve_body\`, per frame) | $(us take_ns) |
| live solver, CPU time (\`live_cpu_ns\`: without the waits for a core) | $(us live_cpu_ns) |

Live against the baseline: $(cget live_over_single) x; $(cget live_share_of_30fps) % of a 30 fps frame. Build type
$btype (use Release for these figures; the issue's bound is 250 µs per body per frame).
MD
} >"$out"
echo "solve results: wrote $out" >&2
