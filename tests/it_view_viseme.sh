#!/usr/bin/env bash
# it_view_viseme: the avatar's mouth follows the server's speech. `reflecta
# serve --voice --speak --speak-device none` hears "start recording" (espeak-ng
# speech as it_voice_serve.sh makes it, played through --voice-file) and
# answers "recording" as Viseme messages; `reflecta view` (headless, the only
# client that renders; `reflecta tap` watches) applies every one of them to the
# mouth and renders images while it speaks, which come back to the server
# (--frames-out).
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
for t in espeak-ng sox; do
    command -v "$t" >/dev/null || { echo "skip: $t not installed"; exit 77; }
done
"$RF_BIN" view --help >/dev/null 2>&1 || { echo "skip: 'view' is not a reflecta verb yet"; exit 77; }
d=$live_dir

# The REFERENCE 4 pipeline: en-us+m3 at 130 wpm, 16 kHz mono, 0.3 s padding.
espeak-ng -v en-us+m3 -s 130 -w "$d/raw.wav" "start recording" &&
    sox -R "$d/raw.wav" -r 16000 -c 1 -b 16 "$d/start.wav" pad 0.3 0.3
check $? "espeak-ng and sox make the voice file"

# The server stops (SIGTERM, a clean stop) once the voice file is played
# and decoded and the answer's last viseme is out, not after a fixed time:
# decoding runs behind real time on a loaded machine. `reflecta tap`
# watches the visemes go out; it sends nothing back. The server and the
# viewer, which must keep up with each other for every image to come back
# before the server stops reading, run ahead of the load where allowed
# (live_prio); --duration and --timeout only bound the run.
said=$("$RF_BIN" say --json recording 2>/dev/null | python3 -c 'import json, sys; print(len(json.load(sys.stdin)))')
sock="unix:$d/s.sock"
mkdir -p "$d/rec"
"${live_prio[@]}" "$RF_BIN" serve --listen "$sock" --wait-clients 2 --duration 100 --timeout 120 \
    --no-keys --record-dir "$d/rec" --frames-out "$d/frames.y4m" \
    --voice --voice-file "$d/start.wav,silence:2" --speak --speak-device none \
    </dev/null 2>"$d/serve.log" &
server=$!
live_pids+=("$server")
wait_for "$d/serve.log" "listening on" 60
"${live_prio[@]}" "$RF_BIN" view "$sock" --headless --size 160x90 --fps 25 --camera face \
    --timeout 150 -v >"$d/view.out" 2>"$d/view.err" &
viewer=$!
live_pids+=("$viewer")
"$RF_BIN" tap "$sock" --timeout 150 >"$d/tap.out" 2>&1 &
tap=$!
live_pids+=("$tap")
wait_for "$d/serve.log" "voice: the voice files have been played" 100
for ((i = 0; i < 1200; i++)); do
    [ "$(grep -c '^viseme ' "$d/tap.out")" -ge "${said:-1}" ] && break
    sleep 0.05
done
kill -TERM "$server" 2>/dev/null
wait_pid "$server" 40
check $? "serve --voice --speak runs with the viewer as its client"
wait_pid "$viewer" 10
check $? "the viewer exits 0 when the server closes"
wait_pid "$tap" 10
sed 's/^/     /' "$d/serve.log" "$d/view.out" "$d/view.err"

sent=$(sed -n 's/.*voice: .* \([0-9][0-9]*\) visemes.*/\1/p' "$d/serve.log" | tail -n 1)
got=$(sed -n 's/^reflecta view: done, .* \([0-9][0-9]*\) visemes, .*/\1/p' "$d/view.err")
speaking=$(sed -n 's/^reflecta view: done, .* \([0-9][0-9]*\) images speaking$/\1/p' "$d/view.err")
images=$(sed -n 's/^reflecta view: done, [0-9]* frames in, \([0-9]*\) images out.*/\1/p' "$d/view.err")
echo "     server sent ${sent:-?} visemes; the viewer applied ${got:-?}, rendered ${images:-?}" \
    "images, ${speaking:-?} of them speaking"
[ -n "$sent" ] && [ "$sent" -ge 3 ] && [ "${got:-0}" = "$sent" ]
check $? "the viewer applies every viseme the server sent (at least 3)"
# "recording" is about 0.7 s of speech, held 0.25 s more: at 25 fps, a dozen images.
[ "${speaking:-0}" -ge 5 ] && [ "${speaking:-0}" -lt "${images:-0}" ]
check $? "images rendered while speaking, and others not"
# The last image may be on its way when the server stops.
back=$(sed -n 's/.*rendered images: \([0-9]*\) received (.*), \([0-9]*\) written.*/\1 \2/p' "$d/serve.log")
echo "     the server received and wrote: ${back:-?}"
awk -v b="$back" -v n="${images:-0}" 'BEGIN { split(b, x, " "); exit !(n > 0 && x[1] >= n - 1 && x[2] >= n - 2) }' &&
    [ -s "$d/frames.y4m" ]
check $? "the server gets the images back and writes them (--frames-out)"
live_finish
