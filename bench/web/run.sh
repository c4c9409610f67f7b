#!/usr/bin/env bash
# bench/web/run.sh BUILD_DIR - the images a browser sends back to `reflecta
# serve --web` and their end-to-end latency (a source frame leaving the
# server to the first image showing it read back by the server), headless
# Chromium with software WebGL, at 640x360 and 30 fps asked, from a
# synthetic 30 fps source. Side by side, one after the other on one machine:
#   page      the page as it is (async readback: readback.js), driven over
#             the DevTools pipe with the Runtime domain only (tests/web_cdp.mjs)
#   page-old  the page's old way (?readback=sync: readPixels at once, the
#             rows flipped in JS, a draw for every frame), same driver
#   page-pw   the page as it is, driven by playwright-core (it_web_page.mjs),
#             whose Network domain copies each image to the driver
#   native    the native viewer (`reflecta view --headless`, Mesa), baseline
# Each run's CPU per image (ms, by process) comes from /proc. Writes
# bench/web/RESULTS.md with the load average before the run.
#   BUILD_DIR  a CMake build dir holding reflecta (use RelWithDebInfo/Release)
# Environment: RF_BENCH_SECONDS (default 20).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
build=$(cd "${1:-build}" && pwd)
bin=$build/reflecta
secs=${RF_BENCH_SECONDS:-20}
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
load=$(cut -d' ' -f1-3 /proc/loadavg)

run() { # run NAME: one server and one client; NAME.log, NAME.cpu.json
    local name=$1 url
    "$bin" serve --source synthetic:fps=30 --listen "unix:$tmp/$name.sock" --web 127.0.0.1:0 \
        --web-size 640x360 --web-fps 30 --wait-clients 1 --duration "$secs" --no-keys \
        --frames-out "$tmp/$name.y4m" </dev/null >"$tmp/$name.log" 2>&1 &
    local server=$!
    python3 "$here/cpu.py" "$server" "$tmp/$name.y4m" >"$tmp/$name.cpu.json" &
    local sampler=$!
    for _ in $(seq 200); do grep -q "client is at" "$tmp/$name.log" && break; sleep 0.1; done
    url=$(grep -o 'http://127.0.0.1:[0-9]*/[^ ]*' "$tmp/$name.log" | head -n 1)
    case $name in
    page) node "$src/tests/web_cdp.mjs" "$url" "{\"seconds\":$((secs + 60))}" ;;
    page-old) node "$src/tests/web_cdp.mjs" "${url%%#*}?readback=sync#${url#*#}" "{\"seconds\":$((secs + 60))}" ;;
    page-pw) node "$src/tests/it_web_page.mjs" "$url" watch "{\"seconds\":$((secs + 60))}" ;;
    native) "$bin" view "unix:$tmp/$name.sock" --headless --size 640x360 --fps 0 --timeout $((secs + 60)) ;;
    esac >"$tmp/$name.out" 2>&1 || true
    wait "$server" || true
    wait "$sampler" || true
}
for name in page page-old page-pw native; do run "$name"; done

row() { # row NAME LABEL
    python3 - "$tmp/$1.log" "$tmp/$1.y4m" "$tmp/$1.cpu.json" "$secs" "$2" <<'PY'
import json, os, re, sys
log, y4m, cpu, secs, label = open(sys.argv[1]).read(), sys.argv[2], json.load(open(sys.argv[3])), float(sys.argv[4]), sys.argv[5]
m = re.search(r"image back: p50 ([0-9.]+) ms, p99 ([0-9.]+) ms \((\d+) frames shown\)", log)
n = 0
if os.path.exists(y4m) and os.path.getsize(y4m) > 0:
    head = open(y4m, "rb").read(100)
    n = (os.path.getsize(y4m) - (head.index(b"\n") + 1)) // (6 + 640 * 360 * 3)
per = cpu.get("cpu_ms_per_image", {})
total = sum(per.values())
top = ", ".join("%s %.0f" % (k, v) for k, v in sorted(per.items(), key=lambda kv: -kv[1]) if v >= 1)
print("| %s | %.1f | %s | %s | %s | %.0f (%s) |" % (label, n / secs, m and round(int(m.group(3)) / secs, 1),
      m and m.group(1), m and m.group(2), total, top))
PY
}
{
    echo "# Web client benchmark results"
    echo
    echo "Produced by \`bash bench/web/run.sh build\` (see the script). Do not edit by hand: run it again."
    echo
    echo "- date: $(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "- machine: $(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1), $(nproc) CPUs; load average before the run: $load"
    echo "- chromium $(dpkg-query -W -f='${Version}' chromium 2>/dev/null || echo '?'), headless, ANGLE on SwiftShader; source synthetic at 30 fps, $secs s a run, 640x360 at 30 fps asked"
    echo
    echo "Images back: the .y4m's images over the source's duration; frames shown: distinct frame"
    echo "times among them; latency (ms) from a frame leaving the source to the first image showing it"
    echo "read back by the server (its summary); CPU: ms a image, all processes of the run (from 4 s"
    echo "after the first image), the largest named. One run after the other, one client each."
    echo
    echo "| client | images back fps | frames shown fps | p50 ms | p99 ms | CPU ms an image |"
    echo "|---|---|---|---|---|---|"
    row page "page (async readback, DevTools pipe driver)"
    row page-old "page, old way (?readback=sync), same driver"
    row page-pw "page, playwright-core driver (Network domain on)"
    row native "native viewer (Mesa, EGL), baseline"
} >"$here/RESULTS.md"
cat "$here/RESULTS.md"
