#!/usr/bin/env bash
# it_live_fuzz: malformed packets and commands never crash the server and
# never stop a recording.
#  1. A recording serve takes 300 malformed protocol connections (random
#     bytes, lengths over the limits, broken protobuf, lying image headers,
#     controls with hostile paths, records cut short) while a healthy client
#     still gets every frame and the take every frame.
#  2. A kinect-osc recording takes 600 malformed datagrams (random bytes,
#     lying bundle lengths, bundles nested too deep, wrong types, no NUL,
#     NaN) with a valid frame every tenth packet: the take holds exactly
#     the valid frames. A vmc source takes the same and stays up.
set -uo pipefail
source "$(dirname "$0")/live_lib.sh"
d="$live_dir"
mkdir -p "$d/rec"

# ---- 1. the protocol stream ----
sock="unix:$d/fuzz.sock"
"$RF_BIN" serve --listen "$sock" --wait-clients 1 --duration 6 --timeout 60 \
    --record "$d/a.mocap" --record-dir "$d/rec" --no-keys </dev/null 2>"$d/a.log" &
srv=$!
live_pids+=("$srv")
"$TOOL" client "$sock" --timeout 60 >"$d/healthy.txt" &
cl=$!
live_pids+=("$cl")
wait_for "$d/a.log" "client 1 connected" 10 || live_fail=1
"$TOOL" fuzz-stream "$sock" 300 12345 >"$d/fuzz.txt"
check $? "fuzz-stream ran ($(cat "$d/fuzz.txt"))"
wait_pid "$srv" 30
check $? "serve survived the malformed records and exited cleanly"
wait_pid "$cl" 10
grep -E "bad client records|refused" "$d/a.log" | head -3
echo "healthy client: $(cat "$d/healthy.txt")"
grep -q "frames=180 first=0 last=179 gaps=0 disorder=0" "$d/healthy.txt"
check $? "the healthy client got every frame in order"
frames=$("$RF_BIN" info "$d/a.mocap" | sed -n 's/^frames: *\([0-9]*\).*/\1/p')
[ "${frames:-0}" -ge 179 ] && [ "${frames:-0}" -le 181 ]
check $? "the recording kept every frame ($frames)"
grep -q "refused recording name" "$d/a.log"
check $? "hostile recording paths were refused"
[ ! -e "$d/escape.mocap" ] && [ ! -e "$RF_TMP/escape.mocap" ] && [ -z "$(ls -A "$d/rec")" ]
check $? "no file was created outside the recording directory"
! grep -qE "runtime error|AddressSanitizer|LeakSanitizer" "$d/a.log"
check $? "no sanitizer report"

# ---- 2. datagrams ----
port=$(live_port)
"$RF_BIN" record --source "kinect-osc:127.0.0.1:$port" -o "$d/b.mocap" --idle-stop 1.5 \
    --timeout 60 </dev/null 2>"$d/b.log" &
rec=$!
live_pids+=("$rec")
wait_for "$d/b.log" "source kinect-osc:" 10 || live_fail=1
"$TOOL" fuzz-udp 127.0.0.1 "$port" 600 777 >"$d/udp.txt"
wait_pid "$rec" 30
check $? "record --source kinect-osc survived 600 malformed datagrams"
grep "rejected" "$d/b.log"
take_json "$d/b.mocap" "$d/b.json"
python3 - "$d/b.json" "$(sed -n 's/valid=//p' "$d/udp.txt")" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
valid = int(sys.argv[2])
bad = 0
for n, f in enumerate(t["frames"]):
    i = 10 * n + 9
    js = f["bodies"][0]["joints"]
    for j, jt in enumerate(js):
        want = (0.1 * j, 0.5, 2.0 + 0.001 * i)
        if jt["state"] != "Tracked" or max(abs(a - b) for a, b in zip(jt["pos"], want)) > 1e-5:
            bad += 1
print("kinect-osc under fuzz: %d frames recorded, %d valid sent, %d bad joints"
      % (len(t["frames"]), valid, bad))
sys.exit(0 if len(t["frames"]) == valid and bad == 0 else 1)
PY
check $? "the take holds exactly the valid frames"
! grep -qE "runtime error|AddressSanitizer|LeakSanitizer" "$d/b.log"
check $? "no sanitizer report"

port=$(live_port)
"$RF_BIN" serve --source "vmc:127.0.0.1:$port" --listen none --timeout 4 --no-keys \
    </dev/null 2>"$d/c.log" &
vs=$!
live_pids+=("$vs")
wait_for "$d/c.log" "source vmc:" 10 || live_fail=1
"$TOOL" fuzz-udp 127.0.0.1 "$port" 600 4242 >/dev/null
wait_pid "$vs" 20
check $? "serve --source vmc survived the same datagrams"
! grep -qE "runtime error|AddressSanitizer|LeakSanitizer" "$d/c.log"
check $? "no sanitizer report"

live_finish
