#!/usr/bin/env bash
# bench/batch/run.sh BUILD_DIR - batch conversion throughput: the same 200
# takes (the tests/data fixtures, copied under new names) converted to FBX
# with `reflecta convert DIR --out-dir OUT --to fbx --force` at --jobs 1
# and --jobs 2, alternately, RF_BENCH_RUNS times each (default 3). Writes
# bench/batch/RESULTS.md: the median wall time of each and their ratio
# (the goal: --jobs 2 at least 1.7x the speed of --jobs 1 on 2 cores).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
cli=$build/reflecta
runs=${RF_BENCH_RUNS:-3}
data=$root/tests/data
results=$here/RESULTS.md
[ -x "$cli" ] || { echo "batch bench: $cli not built" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fixtures=("$data/Ges01_wavehand.csv" "$data/ntu_pose.skeleton" "$data/one_body.skeleton"
    "$data/two_bodies.skeleton" "$data/kinect_small.csv")
mkdir -p "$work/in"
for i in $(seq 1 200); do
    f=${fixtures[$((i % ${#fixtures[@]}))]}
    cp "$f" "$work/in/take$i.${f##*.}"
done
bytes=$(du -sb "$work/in" | cut -f1)

# run JOBS: wall seconds of one batch into $wall.
run() {
    local t0 t1
    t0=$(date +%s.%N)
    "$cli" convert "$work/in" --out-dir "$work/out$1" --to fbx --jobs "$1" --force -q
    t1=$(date +%s.%N)
    wall=$(echo "$t1 - $t0" | bc -l)
}
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }

run 2 # warm-up: the page cache, the output directory
w1=() w2=()
for r in $(seq 1 "$runs"); do
    run 1
    w1+=("$wall")
    run 2
    w2+=("$wall")
    echo "run $r: --jobs 1 ${w1[-1]} s, --jobs 2 ${w2[-1]} s"
done
m1=$(median "${w1[@]}")
m2=$(median "${w2[@]}")
ratio=$(echo "$m1 / $m2" | bc -l)
load=$(cut -d' ' -f1-3 /proc/loadavg)
outputs=$(find "$work/out2" -name '*.fbx' | wc -l)
{
    echo "# Batch conversion benchmark results"
    echo
    echo "Produced by \`bench/batch/run.sh\` (see README.md). Do not edit by hand: run it again:"
    echo "\`bash bench/batch/run.sh BUILD_DIR\` (a RelWithDebInfo or Release build, on an idle machine)."
    echo
    echo "- date: $(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "- machine: $(nproc) CPUs, $(uname -sr); load average before the runs: $load"
    ag=$(cat /proc/sys/kernel/sched_autogroup_enabled 2>/dev/null || echo "?")
    echo "- scheduler autogroup: $ag (1: every process of this session, both workers"
    echo "  included, shares one CPU share against the other sessions' load)"
    echo "- build: \`$build\`, $(cc --version | head -1)"
    echo "- input: 200 takes ($bytes bytes: the 5 fixtures of tests/data, 40 copies each),"
    echo "  converted to FBX (the mannequin included): $outputs outputs"
    echo "- runs: --jobs 1 and --jobs 2 alternately, $runs each after a warm-up; medians"
    echo
    echo "| command | wall (s), each run | median (s) | takes/s | speed vs --jobs 1 |"
    echo "|---|---|---:|---:|---:|"
    printf '| `convert DIR --out-dir OUT --to fbx --jobs 1 --force` | %s | %.2f | %.1f | 1.00 x |\n' \
        "$(printf '%.2f ' "${w1[@]}")" "$m1" "$(echo "200 / $m1" | bc -l)"
    printf '| `convert DIR --out-dir OUT --to fbx --jobs 2 --force` | %s | %.2f | %.1f | **%.2f x** |\n' \
        "$(printf '%.2f ' "${w2[@]}")" "$m2" "$(echo "200 / $m2" | bc -l)" "$ratio"
    echo
    if [ "$(echo "$ratio >= 1.7" | bc -l)" = 1 ]; then
        echo "Goal (--jobs 2 at least 1.7 x --jobs 1): met."
    else
        echo "Goal (--jobs 2 at least 1.7 x --jobs 1): NOT met in this run (load average"
        echo "before the runs: $load; on a loaded machine with autogroup on, a second worker"
        echo "gains little, so compare runs made on an idle machine)."
    fi
} >"$results"
cat "$results"
