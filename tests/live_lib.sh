# live_lib.sh - shared pieces of the live integration tests (sourced by
# tests/it_live_*.sh). Every wait is bounded; everything started is stopped.
: "${RF_BIN:?}" "${RF_TMP:?}"
TOOL="$(dirname "$RF_BIN")/live_tool"
[ -x "$TOOL" ] || { echo "skip: $TOOL not built"; exit 77; }
"$RF_BIN" serve --help >/dev/null 2>&1 || { echo "skip: 'serve' is not a reflecta verb yet"; exit 77; }
command -v python3 >/dev/null || { echo "skip: python3 is needed for the checks"; exit 77; }

live_dir="$RF_TMP/$(basename "$0" .sh).$$"
rm -rf "$live_dir"
mkdir -p "$live_dir"
live_pids=()
live_fail=0
live_cleanup() {
    for p in "${live_pids[@]}"; do kill "$p" 2>/dev/null || true; done
    wait 2>/dev/null || true
    [ -n "${LIVE_KEEP:-}" ] || rm -rf "$live_dir"
}
trap live_cleanup EXIT

# live_prio: a prefix for a peer whose timing a test asserts (a sender
# whose pauses would end a frame early, a receiver that stamps arrival
# times), so that the machine's load does not hold it up: real-time
# priority where allowed, else a higher one, else none. Such peers mostly
# sleep, at their stream's pace.
live_prio=()
if chrt -f 10 true 2>/dev/null; then
    live_prio=(chrt -f 10)
elif nice -n -10 true 2>/dev/null; then
    live_prio=(nice -n -10)
fi

# A UDP/TCP port unlikely to collide with a parallel run.
live_port() { echo $((20000 + (RANDOM * 7 + $$) % 30000)); }

# wait_for FILE PATTERN SECONDS: until PATTERN appears in FILE.
wait_for() {
    local i
    for ((i = 0; i < $3 * 20; i++)); do
        grep -q -- "$2" "$1" 2>/dev/null && return 0
        sleep 0.05
    done
    echo "timed out waiting for '$2' in $1"
    cat "$1" 2>/dev/null || true
    return 1
}

# wait_pid PID SECONDS: waits for a background job, killing it past the limit.
wait_pid() {
    local i
    for ((i = 0; i < $2 * 20; i++)); do
        kill -0 "$1" 2>/dev/null || { wait "$1"; return $?; }
        sleep 0.05
    done
    echo "process $1 did not finish in $2 s; killing it"
    kill "$1" 2>/dev/null || true
    wait "$1" 2>/dev/null || true
    return 124
}

check() { # check CONDITION-STATUS MESSAGE
    if [ "$1" = 0 ]; then echo "ok   $2"; else echo "FAIL $2"; live_fail=1; fi
}

# The take as JSON (through `reflecta convert`), for the python checks.
take_json() { "$RF_BIN" convert "$1" "$2" -q; }

live_finish() {
    [ "$live_fail" = 0 ] && echo "1 passed, 0 failed" || echo "0 passed, 1 failed"
    exit "$live_fail"
}
