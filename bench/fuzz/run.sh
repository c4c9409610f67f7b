#!/usr/bin/env bash
# The long fuzz campaign (issue #18): every libFuzzer target for SECONDS
# (default 600) on its seed corpus, JOBS (default 2) at a time, at nice NICE
# (default 19; 0 when the campaign should not yield to other work),
# then bench/fuzz/RESULTS.md: executions, coverage, corpus and findings per
# target. Builds the targets first (make fuzz) and runs copies of them, so a
# rebuild during the campaign does not change what runs.
#   bench/fuzz/run.sh [-t SECONDS] [-j JOBS] [-n NICE] [TARGET...]
# Regenerate on an idle machine: bash bench/fuzz/run.sh
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
secs=600 jobs=2 niceness=19
while getopts "t:j:n:h" opt; do
    case $opt in
    t) secs=$OPTARG ;;
    j) jobs=$OPTARG ;;
    n) niceness=$OPTARG ;;
    h) sed -n '2,9p' "$0"; exit 0 ;;
    *) exit 2 ;;
    esac
done
shift $((OPTIND - 1))
cd "$root" || exit 2
make --no-print-directory fuzz >/dev/null || { echo "bench/fuzz: make fuzz failed" >&2; exit 2; }
camp="$root/build-fuzz/campaign"
rm -rf "$camp"
mkdir -p "$camp/fuzz"
cp build-fuzz/fuzz/fuzz_* "$camp/fuzz/"
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
dirty=$(git status --porcelain -- src fuzz include 2>/dev/null | grep -q . && echo " (with uncommitted changes)")
start=$(date -u '+%Y-%m-%d %H:%M UTC')
load0=$(cut -d' ' -f1-3 /proc/loadavg)
t0=$(date +%s)
table=$(nice -n "$niceness" bash fuzz/run.sh -t "$secs" -j "$jobs" -T 60 -b "$camp" -o "$camp/run" "$@")
rc=$?
t1=$(date +%s)
load1=$(cut -d' ' -f1-3 /proc/loadavg)
findings=$(grep -c '\*\*' <<<"$table" || true)
{
    echo "# Fuzz campaign"
    echo
    echo "Every libFuzzer target (fuzz/, docs/security.md) for $secs s on its seed corpus"
    echo "(fuzz/corpus/<target>, dictionaries in fuzz/dict), $jobs at a time under \`nice -n $niceness\`,"
    echo "a unit slower than 60 s of wall clock counted as a hang, ASan + UBSan + LeakSanitizer, clang $(clang --version | sed -n 's/.*version \([0-9.]*\).*/\1/p;q')."
    echo "Commit $commit$dirty, started $start, $(( (t1 - t0) / 60 )) min in all."
    echo "Load average (1/5/15 min) at the start: $load0; at the end: $load1 (the machine was"
    echo "shared with other work, so executions per second are lower than an idle machine's)."
    echo
    echo "Regenerate: \`bash bench/fuzz/run.sh\` (\`-t SECONDS\`, \`-j JOBS\`, target names)."
    echo
    echo "Coverage is libFuzzer's count of instrumented edges reached (library and target),"
    echo "features its finer count; corpus the inputs kept."
    echo
    echo "$table"
    echo
    if [ "$rc" = 0 ]; then
        echo "Findings: 0 (no crash, leak, timeout or out-of-memory in any target)."
    else
        echo "Findings: $findings target(s) above (input and log named in the row)."
    fi
} >"$root/bench/fuzz/RESULTS.md.new"
# Fixes found during a campaign are listed by hand below the table: keep them.
if [ -f "$root/bench/fuzz/RESULTS.md" ] && grep -q '^## Fixed' "$root/bench/fuzz/RESULTS.md"; then
    { echo; sed -n '/^## Fixed/,$p' "$root/bench/fuzz/RESULTS.md"; } >>"$root/bench/fuzz/RESULTS.md.new"
fi
mv "$root/bench/fuzz/RESULTS.md.new" "$root/bench/fuzz/RESULTS.md"
echo "bench/fuzz/RESULTS.md written ($findings findings)"
exit $rc
