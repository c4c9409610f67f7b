#!/usr/bin/env bash
# it_voice_words: every command, and some speech that is none, through
# `reflecta voice-test --voice-file`.
# espeak-ng speaks the 12 commands and "stop the car", "hello world",
# "banana" in three voices: en-us at its default 175 words a minute and at
# 140 (the 22050 Hz WAVs espeak-ng writes, resampled by the reader), and
# REFERENCE 4 (en-us+m3 -s 130, sox to 16 kHz mono with 0.3 s padding; -R
# keeps sox's dither repeatable). Each voice's phrases go into one WAV, a
# second of silence apart, decoded by one voice-test run (one model load).
# Every command must come out as that command above the default threshold,
# alone in its stretch of audio; the other phrases must trigger nothing.
# The table of what was heard, with confidences, goes to the log.
set -euo pipefail
bin=${RF_BIN:?}
tmp=${RF_TMP:-/tmp}/it_voice_words
"$bin" voice-test --help >/dev/null 2>&1 || { echo "skip: 'voice-test' is not a reflecta verb yet"; exit 77; }
for t in espeak-ng python3; do
    command -v "$t" >/dev/null || { echo "skip: $t not installed"; exit 77; }
done
rm -rf "$tmp" && mkdir -p "$tmp"

commands=(start_recording stop_recording mark cancel_take body face forward backward up down left
    right)
others=(stop_the_car hello_world banana)
voices=("en-us:-v en-us" "en-us-140:-v en-us -s 140")
if command -v sox >/dev/null; then
    voices+=("reference4:-v en-us+m3 -s 130")
else
    echo "note: sox not installed; the REFERENCE 4 voice is left out"
fi

fail=0
for entry in "${voices[@]}"; do
    voice=${entry%%:*}
    read -r -a flags <<<"${entry#*:}"
    dir=$tmp/$voice
    mkdir -p "$dir"
    for name in "${commands[@]}" "${others[@]}"; do
        espeak-ng "${flags[@]}" -w "$dir/$name.wav" "${name//_/ }"
        if [ "$voice" = reference4 ]; then
            sox -R "$dir/$name.wav" -r 16000 -c 1 -b 16 "$dir/$name.16k.wav" pad 0.3 0.3
            mv "$dir/$name.16k.wav" "$dir/$name.wav"
        fi
    done
    # One WAV: 0.5 s of silence, then each phrase followed by 1 s of it.
    python3 - "$dir" "${commands[@]}" "${others[@]}" <<'EOF'
import sys, wave
d, names = sys.argv[1], sys.argv[2:]
out, spans, rate = [], [], None
for n in names:
    with wave.open("%s/%s.wav" % (d, n)) as w:
        if rate is None:
            rate = w.getframerate()
            out.append(b"\0\0" * (rate // 2))
        assert w.getframerate() == rate and w.getnchannels() == 1 and w.getsampwidth() == 2
        at = sum(len(b) for b in out) // 2
        data = w.readframes(w.getnframes())
    out.append(data)
    spans.append("%s %.3f %.3f" % (n, at / rate, (at + len(data) // 2) / rate))
    out.append(b"\0\0" * rate)
with wave.open(d + "/all.wav", "wb") as w:
    w.setnchannels(1)
    w.setsampwidth(2)
    w.setframerate(rate)
    w.writeframes(b"".join(out))
open(d + "/spans.txt", "w").write("\n".join(spans) + "\n")
EOF
    "$bin" voice-test --json --all --voice-file "$dir/all.wav" >"$dir/heard.jsonl" 2>"$dir/err.txt" || {
        cat "$dir/err.txt"
        echo "FAIL $voice: voice-test failed"
        fail=1
        continue
    }
    # Each phrase's events are those that start inside its span (a little
    # before: the endpointer keeps 100 ms of context, sox pads 300 ms).
    if python3 - "$dir" "$voice" "${commands[*]}" <<'EOF'; then echo "ok   $voice"; else echo "FAIL $voice"; fail=1; fi
import json, sys
d, voice, commands = sys.argv[1], sys.argv[2], sys.argv[3].split()
events = [json.loads(l) for l in open(d + "/heard.jsonl")]
ok = True
used = set()
for line in open(d + "/spans.txt"):
    name, t0, t1 = line.split()
    t0, t1 = float(t0), float(t1)
    mine = [i for i, e in enumerate(events) if t0 - 0.5 <= e["time_s"] < t1]
    used.update(mine)
    ev = [events[i] for i in mine]
    acc = [e for e in ev if e["accepted"]]
    heard = ", ".join("%s%s %.2f" % ("" if e["accepted"] else "rejected ", e["text"] or "-",
                                     e["confidence"]) for e in ev) or "nothing"
    if name in commands:
        good = len(acc) == 1 and acc[0]["command"] == name
        what = "the command %s" % name
    else:
        good = not acc
        what = "no command"
    print("     %-10s %-16s %s%s" % (voice, name, heard, "" if good else "   <- wanted " + what))
    ok = ok and good
stray = [events[i] for i in range(len(events)) if i not in used and events[i]["accepted"]]
for e in stray:
    print("     %-10s stray command %s at %.2f s" % (voice, e["command"], e["time_s"]))
sys.exit(0 if ok and not stray else 1)
EOF
done
exit $fail
