#!/usr/bin/env bash
# bench/solve/run.sh BUILD_DIR [FILE] - the bone solve's cost per frame:
# live (the VMC path), a one-frame take per frame (the baseline), and the
# whole take (exports), side by side in one process. Writes
# bench/solve/RESULTS.md. Environment: RF_BENCH_REPS (default 20).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
file=${2:-$root/tests/data/Ges01_wavehand.csv}
bench=$build/bench/bench_solve
[ -x "$bench" ] || { echo "solve bench: $bench not built" >&2; exit 1; }
kv=$("$bench" "$file" --reps "${RF_BENCH_REPS:-20}")
get() { echo "$kv" | sed -n "s/^$1=//p"; }
us() { awk -v n="$(get "$1")" 'BEGIN {printf "%.1f", n / 1000}'; }
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo 2>/dev/null | head -1)
btype=$(sed -n 's/^CMAKE_BUILD_TYPE:[^=]*=//p' "$build/CMakeCache.txt" 2>/dev/null | head -1)
cat >"$here/RESULTS.md" <<MD
# Bone solve benchmark results

Produced by \`bench/solve/run.sh\` (see README.md). Do not edit by hand: run it again.

- date: $(date -u '+%Y-%m-%d %H:%M UTC')
- machine: ${cpu:-unknown CPU}, $(nproc) CPUs, $(uname -sr); build: $btype
- take: \`$(basename "$file")\`, $(get frames) frames, rig \`$(get rig)\`; median of $(get reps) passes

| path | µs per frame | against the baseline |
|---|---:|---:|
| one-frame take per frame (\`rf_solve_body\` on 1 sample; baseline) | $(us single_ns) | 1.00 x |
| live solver (\`rf_live_solver_update\`: 0.5 s window, rest from the first 5 s) | $(us live_ns) | $(get live_over_single) x |
| whole take (\`rf_solve_body\` on all frames, per frame) | $(us take_ns) | $(get take_over_single) x |

The live solver takes $(get live_share_of_30fps) % of a 30 fps frame's 33.3 ms on one core.
MD
cat "$here/RESULTS.md"
