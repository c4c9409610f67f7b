#!/usr/bin/env bash
# it_view_viseme: the avatar's mouth follows the server's speech. `reflecta
# serve --voice --speak --speak-device none` hears "start recording" (espeak-ng
# speech as it_voice_serve.sh makes it, played through --voice-file) and
# answers "recording" as Viseme messages; `reflecta view` (headless, the only
# client) applies every one of them to the mouth and renders images while it
# speaks, which come back to the server (--frames-out).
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

sock="unix:$d/s.sock"
mkdir -p "$d/rec"
"$RF_BIN" serve --listen "$sock" --wait-clients 1 --duration 6 --timeout 30 --no-keys \
    --record-dir "$d/rec" --frames-out "$d/frames.y4m" \
    --voice --voice-file "$d/start.wav,silence:2" --speak --speak-device none \
    </dev/null 2>"$d/serve.log" &
server=$!
live_pids+=("$server")
for _ in $(seq 100); do [ -S "$d/s.sock" ] && break; sleep 0.05; done
"$RF_BIN" view "$sock" --headless --size 160x90 --fps 25 --camera face --timeout 30 -v \
    >"$d/view.out" 2>"$d/view.err" &
viewer=$!
live_pids+=("$viewer")
wait_pid "$server" 40
check $? "serve --voice --speak runs with the viewer as its client"
wait_pid "$viewer" 10
check $? "the viewer exits 0 when the server closes"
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
