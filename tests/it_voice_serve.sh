#!/usr/bin/env bash
# it_voice_serve: `reflecta serve --voice` on the synthetic source, the voice
# coming from espeak-ng speech (REFERENCE 4: -v en-us+m3 -s 130, sox to 16 kHz
# mono 16-bit with 0.3 s padding, as it_voice.sh makes it) played at real
# pace through --voice-file.
#   1. "start recording", 3 s of silence, "stop recording": the server records
#      one take between the two, as many frames as 30 fps gives for the time
#      between them (> 60), and a client sees both VoiceCommand messages.
#   2. "stop the car": no command, no VoiceCommand, no recording.
#   3. --speak: the answer "recording" reaches a client as Viseme messages at
#      their times, in order, with the visemes of `reflecta say recording`.
#   4. "start recording", "mark", "cancel take": a mark, then the take and its
#      marks are deleted.
# Everything runs on loopback (unix sockets) with bounded waits.
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
for t in espeak-ng sox; do
    command -v "$t" >/dev/null || { echo "skip: $t not installed"; exit 77; }
done
d=$live_dir

speak() { # speak TEXT OUT: the REFERENCE 4 pipeline
    espeak-ng -v en-us+m3 -s 130 -w "$d/raw.wav" "$1" &&
        sox -R "$d/raw.wav" -r 16000 -c 1 -b 16 "$2" pad 0.3 0.3
}
speak "start recording" "$d/start.wav" || exit 1
speak "stop recording" "$d/stop.wav" || exit 1
speak "stop the car" "$d/car.wav" || exit 1
speak "mark" "$d/mark.wav" || exit 1
speak "cancel take" "$d/cancel.wav" || exit 1

# serve_voice TAG VISEMES ARGS...: serve + one voice client (and, with
# TAP=1, `reflecta tap` as a second client); waits for them all. The server
# is stopped (SIGTERM, a clean stop) once it has played and decoded every
# voice file ("the voice files have been played": every command heard is
# acted on by then) and the client has VISEMES Viseme messages, not after a
# fixed time: decoding runs behind real time on a loaded machine. The
# server and the client, whose arrival times are checked, run ahead of the
# load where allowed (live_prio); --duration and --timeout only bound it.
serve_voice() {
    local tag=$1 visemes=$2 sock="unix:$d/$1.sock" clients=1 tap=
    shift 2
    [ "${TAP:-0}" = 1 ] && clients=2
    mkdir -p "$d/$tag.rec"
    "${live_prio[@]}" "$RF_BIN" serve --listen "$sock" --wait-clients $clients --duration 100 \
        --timeout 120 --record-dir "$d/$tag.rec" --no-keys "$@" </dev/null 2>"$d/$tag.log" &
    local server=$!
    live_pids+=("$server")
    "${live_prio[@]}" "$TOOL" voice-client "$sock" --timeout 150 >"$d/$tag.client" &
    local client=$!
    live_pids+=("$client")
    if [ $clients = 2 ]; then
        # tap connects once: not before the server listens.
        wait_for "$d/$tag.log" "listening on" 60
        "$RF_BIN" tap "$sock" --timeout 150 >"$d/$tag.tap" 2>"$d/$tag.tap.err" &
        tap=$!
        live_pids+=("$tap")
    fi
    wait_for "$d/$tag.log" "voice: the voice files have been played" 100
    for ((i = 0; i < 1200; i++)); do
        [ "$(grep -c '^viseme ' "$d/$tag.client")" -ge "$visemes" ] && break
        sleep 0.05
    done
    kill -TERM "$server" 2>/dev/null
    wait_pid "$server" 40 || { cat "$d/$tag.log"; echo "FAIL: serve $tag exited non-zero"; return 1; }
    wait_pid "$client" 10 || { echo "FAIL: the $tag client failed"; return 1; }
    [ -z "$tap" ] || wait_pid "$tap" 10 || { echo "FAIL: reflecta tap failed"; return 1; }
    sed 's/^/     /' "$d/$tag.log"
}

# ---- 1. start, silence, stop ----
serve_voice take 0 --voice --voice-file "$d/start.wav,silence:3,$d/stop.wav"
check $? "serve --voice-file start,silence,stop runs"
heard=$(awk '$1 == "voice" { printf "%s ", $2 }' "$d/take.client")
echo "     client saw: $heard"
[ "$heard" = "start_recording stop_recording " ]
check $? "the client sees the two VoiceCommand messages, in order"
takes=("$d"/take.rec/*.mocap)
[ "${#takes[@]}" = 1 ] && [ -f "${takes[0]}" ]
check $? "one take recorded in --record-dir"
frames=$("$RF_BIN" info --json "${takes[0]}" 2>/dev/null |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["frames"])' 2>/dev/null)
frames=${frames:-0}
# The time between the commands as the client received them, at 30 fps.
expect=$(awk '$1 == "voice" { sub("recv_ns=", "", $3); t[n++] = $3 }
    END { if (n == 2) printf "%.1f", (t[1] - t[0]) / 1e9 * 30; else print 0 }' "$d/take.client")
echo "     recorded $frames frames; 30 fps between the commands gives $expect"
awk -v f="$frames" -v e="$expect" 'BEGIN { d = f - e; if (d < 0) d = -d; exit !(f > 60 && d <= 3 + 0.05 * e) }'
check $? "the take spans the time between the commands (> 60 frames, within 5 %)"
grep -q "^record started" "$d/take.client" && grep -q "^record stopped frames=$frames " "$d/take.client"
check $? "the client sees the take start and stop"

# ---- 2. words outside the grammar ----
serve_voice car 0 --voice --voice-file "$d/car.wav"
check $? "serve --voice-file car runs"
! grep -q "^voice " "$d/car.client" && ! grep -q "^record " "$d/car.client"
check $? "\"stop the car\": no VoiceCommand, no recording event"
[ -z "$(ls "$d/car.rec")" ]
check $? "\"stop the car\": no take"
grep -q "voice: rejected" "$d/car.log"
check $? "\"stop the car\" was heard and rejected"

# ---- 3. the spoken answer's visemes ----
"$RF_BIN" say --json recording >"$d/say.json" 2>/dev/null
python3 -c 'import json, sys; print(" ".join(str(v["viseme"]) for v in json.load(sys.stdin) if v["viseme"]))' \
    <"$d/say.json" >"$d/say.txt"
said=$(python3 -c 'import json, sys; print(len(json.load(sys.stdin)))' <"$d/say.json")
TAP=1 serve_voice speak "${said:-1}" --voice --voice-file "$d/start.wav,silence:2" --speak --speak-device none
check $? "serve --speak runs"
# `reflecta tap` prints the spoken command and the visemes, in order.
tapped=$(awk '$1 == "viseme" && $2 != 0 { printf "%s ", $2 }' "$d/speak.tap")
echo "     tap printed: $(grep -m1 '^voice ' "$d/speak.tap"); visemes ${tapped:-none}"
grep -q "^voice start_recording$" "$d/speak.tap" && [ "$tapped" = "$(cat "$d/say.txt") " ] &&
    grep -Eq "^viseme 0 SILENCE$" "$d/speak.tap"
check $? "reflecta tap prints the VoiceCommand and the Viseme messages"
python3 - "$d/speak.client" "$d/say.txt" <<'EOF'
import sys
vis = []
for line in open(sys.argv[1]):
    f = line.split()
    if f and f[0] == "viseme":
        kv = dict(x.split("=") for x in f[2:])
        vis.append((int(f[1]), int(kv["seq"]), int(kv["t_us"]), int(kv["due_ns"]), int(kv["recv_ns"])))
said = [int(x) for x in open(sys.argv[2]).read().split()]
spoken = [v[0] for v in vis if v[0] != 0]
print("     visemes received: %d, not silence: %s" % (len(vis), " ".join(map(str, spoken))))
print("     `say recording` gives:          %s" % " ".join(map(str, said)))
ok = True
def need(cond, what):
    global ok
    if not cond:
        print("     not so: " + what)
        ok = False
need(len(spoken) >= 3, "at least 3 visemes that are not silence")
need(spoken == said, "the visemes are those of the spoken answer, in order")
need([v[1] for v in vis] == list(range(len(vis))), "their Sequence counts 0, 1, 2, ...")
need(all(a[2] <= b[2] for a, b in zip(vis, vis[1:])), "their TimeUs never decreases")
need(all(a[4] <= b[4] for a, b in zip(vis, vis[1:])), "they arrive in time order")
if len(vis) >= 2:
    span_t = (vis[-1][2] - vis[0][2]) / 1e6
    span_r = (vis[-1][4] - vis[0][4]) / 1e9
    late = max(v[4] - v[3] for v in vis) / 1e6
    print("     TimeUs span %.3f s, arrival span %.3f s, latest %.1f ms after its time" % (span_t, span_r, late))
    need(abs(span_r - span_t) < 0.1, "they arrive at the pace of the speech (within 100 ms)")
    need(late < 100, "none arrives over 100 ms after its time")
sys.exit(0 if ok else 1)
EOF
check $? "--speak: Viseme messages for \"recording\", at their times"
grep -Eq "voice: 1 commands, .*, [1-9][0-9]* visemes" "$d/speak.log"
check $? "--speak: the summary counts the visemes"

# ---- 4. mark, cancel take ----
serve_voice cancel 0 --voice --voice-file "$d/start.wav,silence:0.5,$d/mark.wav,silence:0.5,$d/cancel.wav"
check $? "serve --voice-file start,mark,cancel runs"
heard=$(awk '$1 == "voice" { printf "%s ", $2 }' "$d/cancel.client")
events=$(awk '$1 == "record" { printf "%s%s ", $2, ($5 == "text=cancelled" ? "(cancelled)" : "") }' "$d/cancel.client")
echo "     client saw: $heard/ $events"
[ "$heard" = "start_recording mark cancel_take " ] && [ "$events" = "started mark stopped(cancelled) " ]
check $? "the client sees start, mark, cancel and the take's events"
[ -z "$(ls "$d/cancel.rec")" ] && grep -q "cancelled the take" "$d/cancel.log"
check $? "cancel take deletes the take and its marks"

# ---- usage ----
"$RF_BIN" serve --speak --listen none --no-keys 2>/dev/null
[ $? = 2 ]
check $? "--speak without --voice is a usage error"
"$RF_BIN" serve --voice-file "$d/nope.wav" --listen none --no-keys 2>"$d/nope.err"
[ $? = 1 ] && grep -q "nope.wav" "$d/nope.err"
check $? "a missing voice file fails, naming it"
"$RF_BIN" serve --voice-file "$d/start.wav,silence:x" --listen none --no-keys 2>"$d/sil.err"
[ $? = 1 ] && grep -q "silence" "$d/sil.err"
check $? "a bad silence entry fails"
live_finish
