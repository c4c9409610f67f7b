#!/usr/bin/env bash
# it_web_replay: the page plays a take the server has (serve --source
# replay:Ges01,loop) with pause and scrub, in headless Debian Chromium
# (tests/web_cdp.mjs), through the page's own play / pause button and scrub
# bar:
#   - a page without the token sees the bar, but its pause is refused (the
#     server logs it) and the take plays on;
#   - with the token: pause holds the pose (no frame comes, the frame time
#     shown stays), a seek to 2.5 s while paused shows the take's first
#     frame at or after 2.5 s, once, and stays paused; play goes on from
#     there at the take's pace; every client gets the play state.
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
. "$(dirname "$0")/web_lib.sh"

web_serve "$live_dir/p" --source "replay:$take,loop" --web-size 320x180 --web-fps 15 || live_finish
base=${WEB_URL%%#*}
snap='(() => { const r = window.reflecta, s = r.state; return { t: s.frameTimeUs, frames: s.frames, shown: s.shownTimeUs, pb: s.playback && { ...s.playback }, label: document.getElementById(\"playpause\").textContent, hidden: document.getElementById(\"play\").hidden }; })()'
click='(document.getElementById(\"playpause\").click(), 1)'
seek='(() => { const e = document.getElementById(\"scrub\"); e.value = \"2.5\"; e.dispatchEvent(new Event(\"input\")); return Number(e.value); })()'

# ---- without the token: refused, the take plays on ----
out=$(timeout 120 node "$SRC/tests/web_cdp.mjs" "$base" \
    "{\"seconds\":4,\"actions\":[{\"at\":0.5,\"js\":\"$click\"},{\"at\":1.0,\"js\":\"$snap\"},{\"at\":3.0,\"js\":\"$snap\"}]}")
check $? "the page without the token ran"
echo "$out" | head -c 800; echo
printf '%s' "$out" >"$live_dir/anon.json"

# ---- with the token: pause, seek while paused, play on ----
acts="[{\"at\":0.8,\"js\":\"$click\"},{\"at\":2.3,\"js\":\"$snap\"},{\"at\":4.3,\"js\":\"$snap\"},"
acts+="{\"at\":4.4,\"js\":\"$seek\"},{\"at\":6.0,\"js\":\"$snap\"},{\"at\":6.1,\"js\":\"$click\"},{\"at\":8.6,\"js\":\"$snap\"}]"
out=$(timeout 120 node "$SRC/tests/web_cdp.mjs" "$WEB_URL" "{\"seconds\":10,\"actions\":$acts}")
check $? "the page with the token ran"
echo "$out" | head -c 1500; echo
printf '%s' "$out" >"$live_dir/owner.json"
kill -INT "$WEB_PID" 2>/dev/null
wait_pid "$WEB_PID" 30
check $? "the server stopped"
grep -E "pause|resume|seek" "$live_dir/p.log"
python3 - "$live_dir/anon.json" "$live_dir/owner.json" "$take" "$live_dir/p.log" <<'PY'
import json, sys
anon, owner, take, log = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3], open(sys.argv[4]).read()
fail = 0
def check(ok, what):
    global fail
    print(("ok   " if ok else "FAIL ") + what)
    fail |= not ok
rows = [l.split(",") for l in open(take) if l.strip()]
t0 = int(rows[0][0])
times = [(int(r[0]) - t0) / 10 for r in rows]  # microseconds (100 ns ticks)
dur = times[-1]
for name, res in (("without the token", anon), ("with the token", owner)):
    check(not res.get("errors") and not res.get("error"), "%s: no page errors %s" % (name, res.get("errors") or res.get("error")))
a = [x["value"] for x in anon.get("actions", []) if isinstance(x["value"], dict)]
check(len(a) == 2, "without the token: two snapshots")
if len(a) == 2:
    check(not a[0]["hidden"] and a[0]["pb"] and abs(a[0]["pb"]["duration"] - dur) < 1000,
          "the play bar shows, the take's duration %.2f s (the page's %s)" % (dur / 1e6, a[0]["pb"]))
    check(a[1]["t"] > a[0]["t"] + 1.0e6 and not a[1]["pb"]["paused"],
          "its pause is refused: the take plays on (%.2f s then %.2f s)" % (a[0]["t"] / 1e6, a[1]["t"] / 1e6))
check("refused pause" in log, "the server logged the refusal")
s = [x["value"] for x in owner.get("actions", []) if isinstance(x["value"], dict)]
check(len(s) == 4, "with the token: four snapshots")
if len(s) == 4:
    A, B, C, D = s
    check(A["pb"]["paused"] and A["label"] == "play", "pause: the state says paused (button '%s')" % A["label"])
    check(B["t"] == A["t"] and B["frames"] == A["frames"] and B["shown"] == A["shown"],
          "pause holds the pose: no frame for 2 s (frame time %.3f s, %d frames, shown %.3f s; then %.3f s, %d, %.3f s)"
          % (A["t"] / 1e6, A["frames"], A["shown"] / 1e6, B["t"] / 1e6, B["frames"], B["shown"] / 1e6))
    want = next(t for t in times if t >= 2.5e6)
    # The stream's frame times go on forward; the play state maps them to the take's.
    check(abs(C["pb"]["t"] - want) < 2 and C["t"] == C["pb"]["t"] + C["pb"]["offset"] and C["shown"] == C["t"],
          "seek to 2.5 s while paused shows the take's frame at %.3f s (the page: %.3f s in the take; drawn: %s)"
          % (want / 1e6, (C["t"] - C["pb"]["offset"]) / 1e6, C["shown"] == C["t"]))
    check(C["t"] > B["t"], "the stream's time went on forward (%.3f s after %.3f s)" % (C["t"] / 1e6, B["t"] / 1e6))
    check(C["frames"] == B["frames"] + 1 and C["pb"]["paused"], "one frame, and still paused (%d frames after %d)"
          % (C["frames"], B["frames"]))
    check(not D["pb"]["paused"] and D["label"] == "pause" and 1.2e6 <= D["t"] - C["t"] <= 4.0e6,
          "play goes on from there at the take's pace: %.2f s after 2.5 s of play" % ((D["t"] - C["t"]) / 1e6))
sys.exit(fail)
PY
check $? "pause, seek and play from the page"
live_finish
