#!/usr/bin/env bash
# it_live_window: `reflecta serve --window on` under an Xvfb of its own shows
# what a headless viewer renders. A screenshot of the Xvfb screen must hold
# the window with the viewer's background colour and the figure, pixel for
# pixel the last frame the same run wrote to --frames-out; the title names
# the client, the size and the fps; Escape in the window stops the server,
# whose summary counts the images shown. Without a display, `--window on`
# fails with a clear message and `--window auto` runs without a window.
set -uo pipefail
: "${RF_BIN:?}" "${RF_TMP:?}"
src=${RF_SRC:-$(cd "$(dirname "$0")/.." && pwd)}
command -v Xvfb >/dev/null || { echo "skip: Xvfb is not installed (scripts/deps.sh --test)"; exit 77; }
command -v xwd >/dev/null || { echo "skip: xwd is not installed (x11-apps)"; exit 77; }
"$RF_BIN" serve --help 2>/dev/null | grep -- "--window" >/dev/null || { echo "skip: serve has no --window"; exit 77; }
"$RF_BIN" view --help >/dev/null 2>&1 || { echo "skip: 'view' is not a reflecta verb"; exit 77; }
. "$(dirname "$0")/live_lib.sh"
d=$live_dir
W=320
H=180
# SDL's X11 video opens a D-Bus connection whose buffer libdbus never frees.
export LSAN_OPTIONS="suppressions=$src/tests/lsan_view.supp:print_suppressions=0"

# ---- an X server of our own, on the first free display number ----
Xvfb -displayfd 3 -screen 0 800x600x24 -nolisten tcp -br -nocursor 3>"$d/xvfb.display" \
    2>"$d/xvfb.log" &
live_pids+=($!)
for ((i = 0; i < 200; i++)); do
    [ -s "$d/xvfb.display" ] && break
    sleep 0.05
done
[ -s "$d/xvfb.display" ] || { cat "$d/xvfb.log"; echo "FAIL: Xvfb did not start"; exit 1; }
disp=":$(tr -dc 0-9 <"$d/xvfb.display")"
echo "Xvfb on $disp"

# ---- serve with a window, a headless viewer rendering for it ----
sock="unix:$d/s.sock"
DISPLAY=$disp "$RF_BIN" serve --window on --listen "$sock" --frames-out "$d/live.y4m" \
    --timeout 60 --no-keys </dev/null 2>"$d/serve.log" &
server=$!
live_pids+=("$server")
wait_for "$d/serve.log" "listening on" 20 || live_fail=1
grep -q "window: SDL2 x11" "$d/serve.log"
check $? "serve --window on opens an SDL2 window on X11"
# The viewer must not take the X display: no DISPLAY, and --headless (EGL).
env -u DISPLAY -u WAYLAND_DISPLAY timeout 60 "$RF_BIN" view "$sock" --headless --frames 20 \
    --size ${W}x$H >"$d/view.out" 2>&1
rc=$?
cat "$d/view.out"
check $rc "the headless viewer renders 20 images"
wait_for "$d/serve.log" "window: images shown" 10
check $? "the server reports images shown in its window"

# ---- the screenshot against the last frame written ----
cat >"$d/compare.py" <<'EOF'
import struct, sys

shot, y4m, W, H = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
BG = (41, 43, 51)  # the viewer's clear colour, 0.16 0.17 0.20


def read_xwd(path):
    d = open(path, "rb").read()
    f = struct.unpack(">25I", d[:100])
    hsize, version, fmt, w, h = f[0], f[1], f[2], f[4], f[5]
    order, bpp, bpl, masks, ncolors = f[7], f[11], f[12], f[14:17], f[19]
    assert version == 7 and fmt == 2 and bpp in (24, 32), "unexpected XWD layout"
    shifts = [(m & -m).bit_length() - 1 for m in masks]
    off, n, end = hsize + 12 * ncolors, bpp // 8, "little" if order == 0 else "big"
    rows = []
    for y in range(h):
        b = off + y * bpl
        row = []
        for x in range(w):
            p = int.from_bytes(d[b + x * n : b + x * n + n], end)
            row.append(tuple((p & m) >> s for m, s in zip(masks, shifts)))
        rows.append(row)
    return w, h, rows


def last_y4m_frame(path, w, h):
    d = open(path, "rb").read()
    head = d.index(b"\n") + 1
    assert b" C444" in d[:head] and b"W%d H%d" % (w, h) in d[:head], d[:head]
    size = 6 + 3 * w * h
    count = (len(d) - head) // size
    assert count > 0, "no frame in the .y4m"
    fr = d[head + (count - 1) * size + 6 : head + count * size]
    n = w * h
    rgb = []
    for i in range(n):
        c, u, v = fr[i] - 16, fr[n + i] - 128, fr[2 * n + i] - 128
        px = (1.164 * c + 1.596 * v, 1.164 * c - 0.392 * u - 0.813 * v, 1.164 * c + 2.017 * u)
        rgb.append(tuple(max(0, min(255, int(round(x)))) for x in px))
    return count, [rgb[y * w : (y + 1) * w] for y in range(h)]


def near(p, q, tol):
    return all(abs(a - b) <= tol for a, b in zip(p, q))


def figure(p):
    return max(abs(a - b) for a, b in zip(p, BG)) > 40


sw, sh, px = read_xwd(shot)
# The window: the bounding box of everything not black (the root, -br).
xs = [x for y in range(sh) for x in range(sw) if px[y][x] != (0, 0, 0)]
ys = [y for y in range(sh) if any(p != (0, 0, 0) for p in px[y])]
if not xs:
    print("screen %dx%d: all black, no window" % (sw, sh))
    sys.exit(1)
x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
print("screen %dx%d, window content at %d,%d size %dx%d" % (sw, sh, x0, y0, x1 - x0 + 1, y1 - y0 + 1))
ok = True
if (x1 - x0 + 1, y1 - y0 + 1) != (W, H):
    print("FAIL the window is not the image's %dx%d" % (W, H))
    sys.exit(1)
win = [row[x0 : x1 + 1] for row in px[y0 : y1 + 1]]
bg = sum(near(p, BG, 3) for row in win for p in row)
fig = sum(figure(p) for row in win for p in row)
print("window pixels: %d background %s, %d figure, of %d" % (bg, BG, fig, W * H))
if bg < W * H // 2:
    print("FAIL under half of the window is the viewer's background")
    ok = False
if fig < 300:
    print("FAIL no figure in the window")
    ok = False
count, ref = last_y4m_frame(y4m, W, H)
same = sum(near(win[y][x], ref[y][x], 12) for y in range(H) for x in range(W))
fig_ref = sum(figure(p) for row in ref for p in row)
both = sum(figure(win[y][x]) and figure(ref[y][x]) for y in range(H) for x in range(W))
print("frames-out: %d frames; last frame %d figure pixels, %d of them figure in the window too;"
      " %d of %d pixels within 12 levels" % (count, fig_ref, both, same, W * H))
if same < W * H * 99 // 100 or both < fig_ref * 95 // 100:
    print("FAIL the window does not show the last frame written")
    ok = False
sys.exit(0 if ok else 1)
EOF
# The last image may still be on its way to the screen: a few tries.
shown=1
for attempt in 1 2 3 4 5; do
    sleep 0.4
    xwd -root -display "$disp" -silent >"$d/shot.xwd" || continue
    if python3 "$d/compare.py" "$d/shot.xwd" "$d/live.y4m" $W $H >"$d/compare.out" 2>&1; then
        shown=0
        break
    fi
done
cat "$d/compare.out"
check $shown "the window shows the figure the viewer rendered, as the last frame of --frames-out"
title() { DISPLAY=$disp xdotool search --name '^Reflecta' getwindowname 2>/dev/null | head -1; }
if command -v xdotool >/dev/null; then
    t=$(title)
    echo "title: $t"
    grep -qE "^Reflecta - viewer ${W}x$H [1-9][0-9]*\.[0-9] fps$" <<<"$t"
    check $? "the title names the client (its role), the image size and its rendered fps"
fi

# ---- every pixel format of the protocol, and a letterboxed size ----
cat >"$d/formats.py" <<'EOF'
import socket, struct, subprocess, sys, time

path, disp, shot = sys.argv[1], sys.argv[2], sys.argv[3]
x0, y0, W, H = (int(v) for v in sys.argv[4:8])


def pixel(x, y):  # one pixel of a fresh screenshot of the root window
    subprocess.run(["xwd", "-root", "-display", disp, "-silent", "-out", shot], check=True)
    d = open(shot, "rb").read()
    f = struct.unpack(">25I", d[:100])
    n, end = f[11] // 8, "little" if f[7] == 0 else "big"
    off = f[0] + 12 * f[19] + y * f[12] + x * n
    p = int.from_bytes(d[off : off + n], end)
    return tuple((p & m) >> ((m & -m).bit_length() - 1) for m in f[14:17])


def near(p, q):
    return all(abs(a - b) <= 2 for a, b in zip(p, q))


s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(path)
# A Hello first (CommandMessage: CommandType Hello, Hello { Version 2 }, no
# role): the server takes no image from a client before its Hello.
hello = bytes((0x08, 0x08, 0x72, 0x02, 0x08, 0x02))
s.sendall(struct.pack("<I", len(hello)) + hello)
ok = True
# format, one pixel's bytes, what the window must show; the last image is
# square, so it is letterboxed into the window (black bars left and right).
cases = [(1, bytes((60, 30, 200, 0)), (200, 30, 60), W, H, "BGRA8"),
         (2, bytes((30, 200, 60, 0)), (30, 200, 60), W, H, "RGBA8 (alpha 0 ignored)"),
         (3, bytes((200, 120, 20)), (200, 120, 20), W, H, "RGB8"),
         (4, bytes((150,)), (150, 150, 150), W, H, "GRAY8"),
         (3, bytes((20, 90, 220)), (20, 90, 220), H, H, "RGB8 %dx%d, letterboxed" % (H, H))]
for seq, (fmt, px, want, w, h, name) in enumerate(cases):
    rec = struct.pack("<IHHIIQq", 0x58504652, 32, fmt, w, h, seq, 0) + px * (w * h)
    s.sendall(struct.pack("<I", len(rec) | 0x80000000) + rec)
    for _ in range(40):
        time.sleep(0.05)
        got = pixel(x0 + W // 2, y0 + H // 2)
        if near(got, want):
            break
    good = near(got, want)
    if good and w != W:  # black beside the image, the image inside its box
        bar, edge = pixel(x0 + 5, y0 + H // 2), pixel(x0 + (W - H) // 2 + 5, y0 + H // 2)
        good = bar == (0, 0, 0) and near(edge, want)
        got = "%s, bar %s, image edge %s" % (got, bar, edge)
    print("%s %s: window shows %s, want %s" % ("ok  " if good else "FAIL", name, got, want))
    ok = ok and good
s.close()
sys.exit(0 if ok else 1)
EOF
read -r wx wy <<<"$(sed -n 's/.*window content at \([0-9]*\),\([0-9]*\) .*/\1 \2/p' "$d/compare.out")"
python3 "$d/formats.py" "$d/s.sock" "$disp" "$d/px.xwd" "${wx:-0}" "${wy:-0}" $W $H
check $? "BGRA8, RGBA8, RGB8 and GRAY8 images show in their colours, letterboxed when narrower"
sent=25

# ---- the title again, and Escape in the window ----
if command -v xdotool >/dev/null; then
    sleep 0.6 # a new fps alone waits for the title's next slot (2 a second)
    t=$(title)
    echo "title: $t"
    grep -qE "^Reflecta - unix ${H}x$H [0-9]+\.[0-9] fps$" <<<"$t"
    check $? "the title follows the latest image (a client without a role: its transport)"
    DISPLAY=$disp xdotool search --name '^Reflecta' windowfocus --sync key Escape
    wait_pid "$server" 15
    check $? "Escape in the window stops the server (exit 0)"
    grep -q "window closed: stopping" "$d/serve.log"
    check $? "the log says the window stopped it"
else
    echo "skip title and Escape: no xdotool"
    kill -INT "$server" 2>/dev/null
    wait_pid "$server" 15
    check $? "serve exits 0 on SIGINT"
fi
cat "$d/serve.log"
summary=$(grep "rendered images:" "$d/serve.log")
read -r recv shown_n not_shown <<<"$(sed -n \
    's/.*: \([0-9]*\) received.*, \([0-9]*\) shown, \([0-9]*\) not shown in the window.*/\1 \2 \3/p' \
    <<<"$summary")"
echo "summary: ${recv:-?} received, ${shown_n:-?} shown, ${not_shown:-?} not shown"
[ "${recv:-0}" = $sent ] && [ "${shown_n:-0}" -ge 5 ] && [ $((shown_n + not_shown)) = $sent ]
check $? "the summary: $sent received, shown + not shown = $sent, 5 or more shown"
! grep -qE "runtime error|AddressSanitizer|LeakSanitizer" "$d/serve.log"
check $? "no sanitizer report"

# ---- reflecta record is headless even with a display ----
DISPLAY=$disp "$RF_BIN" record -o "$d/r.mocap" --frames 3 2>"$d/record.log"
rc=$?
! grep -q "serve: window" "$d/record.log" && [ $rc = 0 ]
check $? "record opens no window (and says nothing of one)"

# ---- without a display ----
out=$(env -u DISPLAY -u WAYLAND_DISPLAY -u SDL_VIDEODRIVER "$RF_BIN" serve --window on \
    --listen none --frames 3 --no-keys </dev/null 2>&1)
rc=$?
echo "$out"
[ $rc -ne 0 ] && grep -q "reflecta: window: no display" <<<"$out"
check $? "--window on without a display fails (exit $rc) and says why"
out=$(env -u DISPLAY -u WAYLAND_DISPLAY -u SDL_VIDEODRIVER "$RF_BIN" serve --window auto \
    --listen none --frames 10 --no-keys </dev/null 2>&1)
rc=$?
[ $rc = 0 ] && [ "$(grep -c "window: none (no display" <<<"$out")" = 1 ] &&
    grep -q "^serve: 10 frames" <<<"$out"
check $? "--window auto without a display runs without a window, in one line"
"$RF_BIN" serve --window sometimes --listen none --frames 1 >/dev/null 2>&1
[ $? = 2 ]
check $? "a bad --window value is a usage error (exit 2)"

live_finish
