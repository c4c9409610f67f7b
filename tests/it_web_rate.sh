#!/usr/bin/env bash
# it_web_rate: the images a browser sends back reach the server's .y4m at
# 15 fps or more at 640x360 (issue 16), in headless Debian Chromium with
# software WebGL (ANGLE on SwiftShader). The page is driven over the
# DevTools pipe with the Runtime domain only (tests/web_cdp.mjs): a
# playwright-core driver makes Chromium copy each image, base64, to the
# driver, which costs more than the page's own draw.
#
# A synthetic 30 fps source for RF_WEB_RATE_SECONDS (12), 640x360 at 30 fps
# asked; the rate is the .y4m's images over the source's duration (the
# page's start-up counted against it), and the frames shown (distinct
# frame times, the server's summary) must keep up too: a page repeating one
# frame does not pass. How it decides on a loaded machine: the 1-minute
# load average is read before the run; up to 3 x the cores the page must
# make 15 fps (measured 17 fps at load 13 on 2 cores, this test niced
# among 5 builds and a fuzz campaign); over that, a share of it, 15 x 3 x
# cores / load, and the log says the 15 fps was not checked.
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
. "$(dirname "$0")/web_lib.sh"

secs=${RF_WEB_RATE_SECONDS:-12}
load=$(cut -d' ' -f1 /proc/loadavg)
cores=$(nproc)
need=$(python3 -c "l, c = $load, $cores; print('%.1f' % (15 if l <= 3 * c else 15 * 3 * c / l))")
echo "load $load on $cores cores: $need fps needed"
web_serve "$live_dir/r" --source synthetic:fps=30 --wait-clients 1 --duration "$secs" \
    --frames-out "$live_dir/r.y4m" --web-size 640x360 --web-fps 30 || live_finish
out=$(timeout 120 node "$SRC/tests/web_cdp.mjs" "$WEB_URL" "{\"seconds\":$((secs + 60))}")
rc=$?
echo "$out" | head -c 600
echo
check "$rc" "the page ran (exit $rc)"
wait_pid "$WEB_PID" 30
check $? "the server stopped after $secs s"
grep -E "client [0-9]+ .*(sent|image back)|rendered images" "$live_dir/r.log"
printf '%s' "$out" >"$live_dir/page.json"
python3 - "$live_dir/page.json" "$live_dir/r.y4m" "$live_dir/r.log" "$secs" "$need" <<'PY'
import json, os, re, sys
page, y4m, log = json.load(open(sys.argv[1])), sys.argv[2], open(sys.argv[3]).read()
secs, need = float(sys.argv[4]), float(sys.argv[5])
fail = 0
def check(ok, what):
    global fail
    print(("ok   " if ok else "FAIL ") + what)
    fail |= not ok
check(not page.get("errors") and not page.get("error"), "no page errors %s" % (page.get("errors") or page.get("error")))
head = open(y4m, "rb").read(100)
check(head.startswith(b"YUV4MPEG2 W640 H360"), "the .y4m is 640x360")
n = (os.path.getsize(y4m) - (head.index(b"\n") + 1)) // (6 + 640 * 360 * 3)
fps = n / secs
check(fps >= need, "%d images in the .y4m over the %.0f s source: %.1f fps >= %.1f" % (n, secs, fps, need))
m = re.search(r"image back: p50 ([0-9.]+) ms, p99 ([0-9.]+) ms \((\d+) frames shown\)", log)
shown = int(m.group(3)) if m else 0
check(shown / secs >= need, "%d distinct frames shown: %.1f fps >= %.1f (latency p50 %s ms, p99 %s ms)"
      % (shown, shown / secs, need, m and m.group(1), m and m.group(2)))
m = re.search(r"rendered images: (\d+) received .*?(\d+) written, (\d+) not written", log)
# (a starved writer thread may drop a few on a loaded machine: a queue of 4)
check(m and int(m.group(3)) <= 0.1 * int(m.group(1)), "the writer kept the images (%s)" % (m and m.group(0)))
sys.exit(fail)
PY
check $? "images back at the rate"
live_finish
