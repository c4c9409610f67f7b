#!/usr/bin/env bash
# bench/bvh/run.sh BUILD_DIR [FILE] - BVH read/write throughput of
# libreflecta, and whole-process read time against `assimp info` on the
# same file. Writes bench/bvh/RESULTS.md (see README.md for how to read it).
#   BUILD_DIR  a CMake build dir holding bench/bench_bvh (and reflecta)
#   FILE       default: CMU 01_01 x10 (20.7 MB), made in a temporary
#              directory from $RF_SHARED_DATA/bvh/cmu_01_01.bvh: its
#              hierarchy, then its motion rows ten times (Frames: x10)
# Environment: RF_BENCH_BASE, another reflecta binary (the code before a
# change) timed side by side as `reflecta info` of the baseline.
# Environment: RF_BENCH_RUNS (whole-process runs, default 20),
# RF_BENCH_REPS (in-process repetitions, default 30).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
cmu=${RF_SHARED_DATA:-$root/../shared/data}/bvh/cmu_01_01.bvh
file=${2:-}
base_cli=${RF_BENCH_BASE:-}
runs=${RF_BENCH_RUNS:-20}
reps=${RF_BENCH_REPS:-30}
bench=$build/bench/bench_bvh
cli=$build/reflecta
results=$here/RESULTS.md

[ -x "$bench" ] || { echo "bvh bench: $bench not built" >&2; exit 1; }
tmpdir=$(mktemp -d)
if [ -z "$file" ]; then
    [ -f "$cmu" ] || { echo "bvh bench: no input file $cmu" >&2; exit 1; }
    file=$tmpdir/cmu_01_01_x10.bvh
    awk 'BEGIN {m = 0} m == 0 {h = h $0 "\n"} /^MOTION/ {m = 1; next}
         m == 1 && /^Frames:/ {n = $2; next} m == 1 && /^Frame Time:/ {ft = $0; m = 2; next}
         m == 2 && NF {rows[++r] = $0}
         END {printf "%sFrames: %d\n%s\n", h, n * 10, ft;
              for (k = 0; k < 10; k++) for (i = 1; i <= r; i++) print rows[i]}' "$cmu" >"$file"
fi
[ -f "$file" ] || { echo "bvh bench: no input file $file" >&2; exit 1; }

# Wall-clock microseconds into $now: bash's $EPOCHREALTIME when there is
# one (no process of its own, no subshell), else date.
if [ -n "${EPOCHREALTIME:-}" ]; then
    stamp() {
        local t=${EPOCHREALTIME/[.,]/}
        now=$((10#$t))
    }
else
    stamp() { now=$(($(date +%s%N) / 1000)); }
fi

# Children's user + system CPU time so far, in ms, into $cpu_ms: from the
# `times` builtin (its second line), run in this shell so that no process
# of the measurement's own is counted.
timesf=$(mktemp)
trap 'rm -f "$timesf"; rm -rf "$tmpdir"' EXIT
to_ms() { # "1m2.345s" -> 62345
    local v=$1 m s
    m=${v%%m*}
    s=${v#*m}
    s=${s%s}
    echo $((10#$m * 60000 + 10#${s%.*} * 1000 + 10#${s#*.}))
}
child_cpu() {
    local l1 u s
    times >"$timesf"
    { read -r l1; read -r u s; } <"$timesf"
    cpu_ms=$(($(to_ms "$u") + $(to_ms "$s")))
}

# Runs a command $runs times after one warm-up run. Sets m_wall (median
# wall ms) and m_cpu (mean user + system CPU ms), "n/a" when it fails.
measure() {
    local t0 c0 times=()
    m_wall=n/a
    m_cpu=n/a
    "$@" >/dev/null 2>&1 || return 0
    child_cpu
    c0=$cpu_ms
    for ((i = 0; i < runs; i++)); do
        stamp
        t0=$now
        "$@" >/dev/null 2>&1
        stamp
        times+=($((now - t0)))
    done
    child_cpu
    m_cpu=$(awk -v c="$((cpu_ms - c0))" -v n="$runs" 'BEGIN {printf "%.1f", c / n}')
    m_wall=$(printf '%s\n' "${times[@]}" | sort -n |
        awk '{a[NR] = $1} END {m = (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2;
                               printf "%.2f", m / 1000}')
}

echo "bvh bench: $file"
kv=$("$bench" "$file" --reps "$reps")
get() { echo "$kv" | sed -n "s/^$1=//p"; }
bytes=$(get bytes)

load_before=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)
measure "$bench" --noop
noop_ms=$m_wall noop_cpu=$m_cpu
measure "$bench" "$file" --once
once_ms=$m_wall once_cpu=$m_cpu
info_ms=n/a info_cpu=n/a
if [ -x "$cli" ]; then
    measure "$cli" info "$file"
    info_ms=$m_wall info_cpu=$m_cpu
fi
jit_ms=n/a jit_cpu=n/a
if [ -x "$cli" ]; then
    measure "$cli" info --jitter "$file"
    jit_ms=$m_wall jit_cpu=$m_cpu
fi
base_ms=n/a base_cpu=n/a
if [ -n "$base_cli" ] && [ -x "$base_cli" ]; then
    measure "$base_cli" info "$file"
    base_ms=$m_wall base_cpu=$m_cpu
fi
assimp_ms=n/a assimp_cpu=n/a assimp_ver="not installed"
if command -v assimp >/dev/null; then
    measure assimp info "$file"
    assimp_ms=$m_wall assimp_cpu=$m_cpu
    assimp_ver=$(assimp version 2>/dev/null | grep -io 'version [0-9.]*' | head -1 || true)
fi
load_after=$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)

# MB/s of the input file for a time in ms; a / b; a minus process start.
# (Parentheses matter: in awk, `printf ..., x > y` redirects to a file.)
mbs() {
    [ "$1" = n/a ] && { echo n/a; return; }
    awk -v b="$bytes" -v t="$1" 'BEGIN {printf "%.1f", (t > 0) ? b / 1e3 / t : 0}'
}
ratio() {
    { [ "$1" = n/a ] || [ "$2" = n/a ]; } && { echo n/a; return; }
    awk -v a="$1" -v b="$2" 'BEGIN {printf "%.1f", (b > 0) ? a / b : 0}'
}
net() {
    { [ "$1" = n/a ] || [ "$noop_ms" = n/a ]; } && { echo n/a; return; }
    awk -v a="$1" -v b="$noop_ms" 'BEGIN {d = a - b; printf "%.2f", (d > 0.01) ? d : 0.01}'
}

cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo 2>/dev/null | head -1)
cc=$(sed -n 's/^CMAKE_C_COMPILER:[^=]*=//p' "$build/CMakeCache.txt" 2>/dev/null | head -1)
cc_ver=$("${cc:-cc}" --version 2>/dev/null | head -1 || true)
btype=$(sed -n 's/^CMAKE_BUILD_TYPE:[^=]*=//p' "$build/CMakeCache.txt" 2>/dev/null | head -1)
parse_goal=$(awk -v m="$(get parse_mb_s)" 'BEGIN {print ((m + 0 >= 100) ? "met" : "NOT met")}')
r_once=$(ratio "$assimp_ms" "$once_ms")
r_info=$(ratio "$assimp_ms" "$info_ms")
info_goal=$(awk -v r="$r_info" 'BEGIN {print ((r != "n/a" && r + 0 >= 5) ? "met" : "NOT met")}')
ratio_goal=$(awk -v r="$r_once" 'BEGIN {print ((r != "n/a" && r + 0 >= 5) ? "met" : "NOT met")}')

cat >"$results" <<MD
# BVH benchmark results

Produced by \`bench/bvh/run.sh\` (see README.md). Do not edit by hand: run it again.

- date: $(date -u '+%Y-%m-%d %H:%M UTC')
- machine: ${cpu:-unknown CPU}, $(nproc) CPUs, $(uname -sr)
- build: \`$build\` ($btype), ${cc_ver:-unknown compiler}
- file: \`$(basename "$file")\`, $bytes bytes, $(get frames) frames, $(get joints) joints
  (End Sites included), $(get channels) channels
- in-process figures: median of $reps repetitions; whole-process: median of $runs runs
  after a warm-up (file in the page cache); 1 MB = 10^6 bytes of the input file
- assimp: ${assimp_ver:-unknown version}

## In process (libreflecta)

| operation | time (ms) | MB/s |
|---|---:|---:|
| \`rf_bvh_parse\` (text in memory) | $(get parse_ms) | **$(get parse_mb_s)** (best run $(get parse_best_mb_s)) |
| \`rf_bvh_read_file\` (open + read + parse) | $(get read_file_ms) | $(get read_file_mb_s) |
| take reader: \`rf_reader_open\` + \`rf_reader_next\` for all $(get take_frames) frames (FK, metres) | $(get take_ms) | $(get take_mb_s) |
| the same, \`rf_reader_want(r, 0)\` (no joint values: no FK, as \`reflecta info\`) | $(get take_nofk_ms) | $(get take_nofk_mb_s) |
| \`rf_bvh_write\` to a file ($(get write_bytes) bytes out) | $(get write_ms) | **$(get write_mb_s)** (of output) |

## Whole process, same file

| command | wall (ms) | MB/s | assimp wall / this | CPU (ms) | assimp CPU / this |
|---|---:|---:|---:|---:|---:|
| \`bench_bvh --noop\` (process start, no file) | $noop_ms | | | $noop_cpu | |
| \`bench_bvh FILE --once\` (read the BVH once) | $once_ms | $(mbs "$once_ms") | **$r_once x** | $once_cpu | $(ratio "$assimp_cpu" "$once_cpu") x |
| \`reflecta info FILE\` (read as a take, stats; no FK) | $info_ms | $(mbs "$info_ms") | **$(ratio "$assimp_ms" "$info_ms") x** | $info_cpu | $(ratio "$assimp_cpu" "$info_cpu") x |
| \`reflecta info --jitter FILE\` (positions: FK) | $jit_ms | $(mbs "$jit_ms") | $(ratio "$assimp_ms" "$jit_ms") x | $jit_cpu | $(ratio "$assimp_cpu" "$jit_cpu") x |
| baseline \`reflecta info FILE\` (\`${base_cli:-RF_BENCH_BASE unset}\`) | $base_ms | $(mbs "$base_ms") | $(ratio "$assimp_ms" "$base_ms") x | $base_cpu | $(ratio "$assimp_cpu" "$base_cpu") x |
| \`assimp info FILE\` | $assimp_ms | $(mbs "$assimp_ms") | 1.0 x | $assimp_cpu | 1.0 x |

Wall is the median of the runs, CPU the mean user + system time of one run (from bash's
\`times\`); CPU time is the steadier figure on a busy machine. Net of process start (wall,
each minus \`--noop\`): bench_bvh --once $(net "$once_ms") ms, reflecta info $(net "$info_ms") ms,
assimp info $(net "$assimp_ms") ms (ratio $(ratio "$(net "$assimp_ms")" "$(net "$once_ms")") x).
Load average (1, 5, 15 min) before the whole-process runs: $load_before; after: $load_after
on $(nproc) CPUs.

## Goals (issue 3)

- reading at 100 MB/s or more: $(get parse_mb_s) MB/s parsing in memory, $(get read_file_mb_s) MB/s
  from the file: **$parse_goal**
- at least 5x faster than assimp, whole process against whole process: $r_once x by wall
  time, $(ratio "$assimp_cpu" "$once_cpu") x by CPU time: **$ratio_goal** (judged on wall time)

## Goal (issue 17)

- \`reflecta info\` on the 20 MB BVH at least 5x faster than \`assimp info\`, whole process,
  in one run: $r_info x by wall time, $(ratio "$assimp_cpu" "$info_cpu") x by CPU time:
  **$info_goal** (judged on wall time); the baseline binary in the same run:
  $(ratio "$assimp_ms" "$base_ms") x, so $(ratio "$base_ms" "$info_ms") x faster than before
MD

cat "$results"
