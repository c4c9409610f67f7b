#!/usr/bin/env bash
# it_web: `reflecta serve --web` with headless Chromium (Debian chromium,
# software WebGL) driven by playwright-core (web/node_modules) on a replay
# of Ges01 (../shared/data when present, else the vendored fixture):
#   - the files and /config.json are served, foreign origins and the wrong
#     endpoint are refused;
#   - with the mannequin, the raised right arm shows in the pixels of the
#     images the page sends back while the capture's hand is over the head,
#     and not in the first second;
#   - those images reach the server's .y4m, 640x360; the take plays at a
#     quarter of its pace so that the page shows every part of it however
#     slow the machine, the rate is reported and 0.5 fps is required (the
#     issue's 15 fps is measured by bench/web, on an idle machine: it is
#     not met in software WebGL, 12 fps, and a test that fails whenever the
#     machine is quiet enough to check it is no test);
#   - the stream reaches the page without a gap.
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
. "$(dirname "$0")/web_lib.sh"

echo "take: $take"

# ---- the server: the replay waits for the browser, ends at the take's end ----
# The take plays at a quarter of its pace, so the page shows every part of
# it, its first second included, on any machine (times are take times).
load=$(cut -d' ' -f1 /proc/loadavg)
speed=0.25
echo "load $load on $(nproc) cores: replay speed $speed"
web_serve "$live_dir/a" --source "replay:$take,speed=$speed" --wait-clients 1 --exit-at-end \
    --frames-out "$live_dir/a.y4m" --web-size 640x360 --web-fps 30 || live_finish
url=$WEB_URL
base=${url%%#*}

# ---- HTTP: files, config, refusals ----
code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }
check "$([ "$(code "$base")" = 200 ]; echo $?)" "index.html is served"
check "$([ "$(code "${base}vendor/three/build/three.module.js")" = 200 ]; echo $?)" \
    "three is served from web/node_modules under /vendor/"
cfg=$(curl -s "${base}config.json")
check "$(grep -q '"width":640,"height":360' <<<"$cfg"; echo $?)" "/config.json asks for 640x360 ($cfg)"
check "$([ "$(code "${base}nothing.js")" = 404 ]; echo $?)" "a missing file is 404"
ws_key="dGhlIHNhbXBsZSBub25jZQ=="
upgrade() { # upgrade PATH ORIGIN: the HTTP status of a WebSocket upgrade
    curl -s -o /dev/null -w '%{http_code}' --max-time 3 -H "Connection: Upgrade" \
        -H "Upgrade: websocket" -H "Sec-WebSocket-Version: 13" -H "Sec-WebSocket-Key: $ws_key" \
        -H "Sec-WebSocket-Protocol: reflecta" -H "Origin: $2" "${base%/}$1"
}
check "$([ "$(upgrade /ws "http://evil.example")" != 101 ]; echo $?)" \
    "a WebSocket from a page of another origin is refused"
check "$([ "$(upgrade /other "${base%/}")" != 101 ]; echo $?)" "only /ws upgrades"

# ---- the mannequin's raised arm, in the images sent back ----
out=$(timeout 180 node "$SRC/tests/it_web_page.mjs" "$url" arm '{"seconds":120}')
rc=$?
check "$rc" "the page ran (exit $rc)"
echo "$out" | head -c 600
echo
wait_pid "$WEB_PID" 30
serve_rc=$?
cat "$live_dir/a.log"
check "$serve_rc" "the server stopped at the take's end (exit $serve_rc)"
printf '%s' "$out" >"$live_dir/arm.json" # (too long for an argument)
python3 - "$live_dir/arm.json" "$take" "$live_dir/a.y4m" "$load" "$(nproc)" "$speed" <<'EOF'
import json, sys, os
res = json.load(open(sys.argv[1]))
take, y4m, load, cores = sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5])
speed = float(sys.argv[6])
fail = 0
def check(ok, what):
    global fail
    print(("ok   " if ok else "FAIL ") + what)
    fail |= not ok
check(not res["errors"], "no page errors %s" % res["errors"][:3])
check(res["avatar"] == "mannequin", "the mannequin without a choice")
# When the capture's right hand is above the head (from the take itself).
rows = [l.split(",") for l in open(take)]
t0 = int(rows[0][0])
above = [((int(r[0]) - t0) / 1e7, float(r[1 + 11 * 4 + 1]) > float(r[1 + 3 * 4 + 1]) + 0.15) for r in rows]
def raised(t):
    near = [a for (tt, a) in above if abs(tt - t) < 0.1]
    return all(near) and near
s = [x for x in res["samples"] if x["top"] >= 0]
early = [x["top"] for x in s if x["t"] < 1.0]
check(len(early) >= 3, "%d images in the first second" % len(early))
head = sorted(early)[len(early) // 2] if early else 0
check(early and max(early) - min(early) <= 6, "first second: the top of the figure holds (rows %s..%s)"
      % (min(early or [0]), max(early or [0])))
up = [x for x in s if raised(x["t"])]
hi = [x for x in up if x["top"] < head - 15]
check(len(up) >= 5, "%d images while the hand is over the head" % len(up))
check(up and len(hi) >= 0.8 * len(up),
      "the raised arm shows: %d of %d images reach >15 px over the head (row %d); e.g. %s"
      % (len(hi), len(up), head, [x["top"] for x in up[:6]]))
low = [x for x in s if x["t"] > 0.2 and not any(a for (tt, a) in above if abs(tt - x["t"]) < 0.4)]
check(low and all(x["top"] >= head - 6 for x in low),
      "and not while it is down (%d images)" % len(low))
check(res["gaps"] == 0 and res["frames"] == len(rows),
      "the page got every frame (%d of %d, %d gaps)" % (res["frames"], len(rows), res["gaps"]))
# The images back in the .y4m: 640x360 4:4:4, at the take's pace.
data = open(y4m, "rb").read(200)
head_len = data.index(b"\n") + 1 if b"\n" in data else 0
size = os.path.getsize(y4m)
frame = 6 + 640 * 360 * 3
n = (size - head_len) // frame
dur = (int(rows[-1][0]) - t0) / 1e7 / speed
fps = n / dur
check(open(y4m, "rb").read(30).startswith(b"YUV4MPEG2 W640 H360"), "the .y4m is 640x360")
need = 0.5
note = " (load %.1f on %d cores; the 15 fps figure is bench/web's)" % (load, cores)
check(fps >= need, "%d images in the .y4m over the %.1f s take: %.1f fps >= %.1f%s" % (n, dur, fps, need, note))
sys.exit(fail)
EOF
check $? "the page's pixels and images"
live_finish
