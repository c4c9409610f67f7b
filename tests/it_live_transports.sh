#!/usr/bin/env bash
# it_live_transports: every transport and the commands around the loop.
#  - unix:, fifo:, tcp:127.0.0.1: the same 2 s stream reaches a client whole;
#  - a non-loopback tcp address is refused without --allow-remote, and
#    without a token with it (nothing is bound in either case);
#  - with --token, a client without it gets no frame, one with it gets all;
#  - replay: a recorded take served at 4x reaches a client whole;
#  - a bad source is reported and the server keeps running;
#  - rendered images from a client land in --frames-out (.y4m), fps reported;
#  - recording by client control (start NAME, mark, stop) and by keys on stdin;
#  - `reflecta tap` prints the stream.
set -uo pipefail
source "$(dirname "$0")/live_lib.sh"
d="$live_dir"

# stream ADDR TAG [serve options...]: a 2 s stream to one client.
stream() {
    local addr=$1 tag=$2
    shift 2
    "$RF_BIN" serve --listen "$addr" --wait-clients 1 --duration 2 --timeout 30 --no-keys "$@" \
        </dev/null 2>"$d/$tag.log" &
    local srv=$!
    live_pids+=("$srv")
    "$TOOL" client "$addr" --timeout 30 >"$d/$tag.txt"
    wait_pid "$srv" 30
}

for t in "unix:$d/s.sock" "fifo:$d/pipes" "tcp:127.0.0.1:$(live_port)"; do
    tag=${t%%:*}
    stream "$t" "$tag"
    rc=$?
    echo "$tag: $(cat "$d/$tag.txt")"
    [ "$rc" = 0 ] && grep -q "frames=60 first=0 last=59 gaps=0 disorder=0" "$d/$tag.txt"
    check $? "$tag: every frame, in order"
done
[ ! -e "$d/s.sock" ] && [ ! -e "$d/pipes" ]
check $? "the socket file and the FIFOs are removed at exit"

# Remote addresses.
out=$("$RF_BIN" serve --listen tcp:0.0.0.0:$(live_port) --no-keys --timeout 1 2>&1 </dev/null)
[ $? != 0 ] && echo "$out" | grep -q "allow-remote"
check $? "a non-loopback address is refused without --allow-remote"
out=$("$RF_BIN" serve --listen tcp:0.0.0.0:$(live_port) --allow-remote --no-keys --timeout 1 \
    2>&1 </dev/null)
[ $? != 0 ] && echo "$out" | grep -q "token"
check $? "--allow-remote without a token is refused"

# A token on loopback tcp.
port=$(live_port)
"$RF_BIN" serve --listen "tcp:127.0.0.1:$port" --token s3cret --duration 3 --timeout 30 \
    --no-keys </dev/null 2>"$d/tok.log" &
srv=$!
live_pids+=("$srv")
"$TOOL" client "tcp:127.0.0.1:$port" --timeout 2.5 >"$d/notok.txt" &
bad=$!
RF_LIVE_TOKEN=s3cret "$TOOL" client "tcp:127.0.0.1:$port" --timeout 10 >"$d/tok.txt"
wait_pid "$bad" 10
wait_pid "$srv" 20
echo "without token: $(cat "$d/notok.txt")"
echo "with token: $(cat "$d/tok.txt")"
grep -q "^frames=0 " "$d/notok.txt" && grep -qE "^frames=(8[0-9]|9[0-9]) .*gaps=0 disorder=0" "$d/tok.txt"
check $? "with --token only the client that has it gets frames"

# Replay of a recorded take.
"$RF_BIN" record --source synthetic:bodies=2 -o "$d/take.mocap" --duration 2 -q
stream "unix:$d/r.sock" replay --source "replay:$d/take.mocap,speed=4" --exit-at-end
echo "replay: $(cat "$d/replay.txt")"
grep -q "frames=60 first=0 last=59 gaps=0" "$d/replay.txt"
check $? "replay: the take's 60 frames, at 4x"

# A bad source is reported and the server keeps serving.
"$RF_BIN" serve --source "replay:$d/missing.mocap" --listen "unix:$d/bad.sock" --timeout 2.5 \
    --no-keys </dev/null 2>"$d/badsrc.log" &
srv=$!
live_pids+=("$srv")
"$TOOL" client "unix:$d/bad.sock" --timeout 1 >"$d/badsrc.txt"
crc=$?
wait_pid "$srv" 10
src=$?
grep -c "source: " "$d/badsrc.log" | sed 's/^/source errors reported: /'
[ "$crc" = 0 ] && [ "$src" = 0 ] && grep -q "missing.mocap" "$d/badsrc.log"
check $? "a bad source is reported; the server stays up and takes clients"

# Rendered images back to the server.
"$RF_BIN" serve --listen "unix:$d/img.sock" --wait-clients 1 --duration 2 --timeout 30 --no-keys \
    --frames-out "$d/out.y4m" </dev/null 2>"$d/img.log" &
srv=$!
live_pids+=("$srv")
"$TOOL" client "unix:$d/img.sock" --timeout 30 --images 30 --image-size 320x180 >"$d/img.txt"
wait_pid "$srv" 30
grep "rendered images" "$d/img.log"
python3 - "$d/out.y4m" <<'EOF'
import sys
data = open(sys.argv[1], "rb").read()
head, _, rest = data.partition(b"\n")
w = h = 0
for tok in head.split():
    if tok.startswith(b"W"): w = int(tok[1:])
    if tok.startswith(b"H"): h = int(tok[1:])
frame = len(b"FRAME\n") + w * h * 3
n = len(rest) // frame
print("y4m: %s, %d frames of %dx%d" % (head.decode(), n, w, h))
ok = head.startswith(b"YUV4MPEG2") and w == 320 and h == 180 and n >= 25 and len(rest) == n * frame
sys.exit(0 if ok else 1)
EOF
check $? "rendered images are written to --frames-out"

# Recording by client control and by keys.
"$RF_BIN" serve --listen "unix:$d/ctl.sock" --record-dir "$d" --timeout 40 --duration 10 \
    --no-keys </dev/null 2>"$d/ctl.log" &
srv=$!
live_pids+=("$srv")
wait_for "$d/ctl.log" "listening" 10
"$RF_BIN" tap "unix:$d/ctl.sock" --start ctl.mocap >/dev/null
sleep 1
"$RF_BIN" tap "unix:$d/ctl.sock" --mark hello >/dev/null
sleep 0.5
"$RF_BIN" tap "unix:$d/ctl.sock" --stop >/dev/null
"$RF_BIN" tap "unix:$d/ctl.sock" --count 3 >"$d/tap.txt"
wait_pid "$srv" 20
n=$("$RF_BIN" info "$d/ctl.mocap" 2>/dev/null | sed -n 's/^frames: *\([0-9]*\).*/\1/p')
echo "control: ${n:-no} frames recorded, marks: $(cat "$d/ctl.mocap.marks" 2>/dev/null)"
grep -q "hello" "$d/ctl.mocap.marks" 2>/dev/null && [ "${n:-0}" -ge 20 ]
check $? "start / mark / stop by client control"
[ "$live_fail" = 0 ] || grep -v "connected\|left" "$d/ctl.log"
head -3 "$d/tap.txt"
grep -q "^frame .* bodies=1 face=yes latency=" "$d/tap.txt" && grep -q "^tap: 3 frames" "$d/tap.txt"
check $? "reflecta tap prints the stream"

mkdir -p "$d/keys"
(sleep 0.6; printf 'r'; sleep 1.2; printf 'm'; sleep 0.3; printf 's\n'; sleep 0.3; printf 'q\n') |
    "$RF_BIN" serve --listen none --record-dir "$d/keys" --timeout 20 2>"$d/keys.log"
take=$(ls "$d"/keys/take-*.mocap 2>/dev/null | head -1)
n=$([ -n "$take" ] && "$RF_BIN" info "$take" | sed -n 's/^frames: *\([0-9]*\).*/\1/p')
echo "keys: ${take:-no take}, ${n:-0} frames"
[ -n "$take" ] && [ "${n:-0}" -ge 30 ] && [ -s "$take.marks" ]
check $? "recording by keys on standard input (r, m, s, q)"

# Compatibility both ways, checked with protoc: a 2015 decoder (legacy.proto)
# reads a new frame message; a 2015 message (encoded by protoc) decodes.
if command -v protoc >/dev/null; then
    proto="$RF_SRC/proto"
    "$TOOL" encode-sample "$d/new.bin"
    protoc --proto_path="$proto" --decode=reflecta.legacy.CommandMessage "$proto/legacy.proto" <"$d/new.bin" \
        >"$d/new.txt"
    n=$(grep -c "^  SkeletonTransforms {" "$d/new.txt")
    protoc --proto_path="$proto" --decode=reflecta.protocol.CommandMessage \
        "$proto/protocol.proto" <"$d/new.bin" >"$d/new2.txt"
    [ "$(head -1 "$d/new.txt")" = "CommandType: KinectBody" ] && [ "$n" = 25 ] &&
        [ "$(grep -c "^Bodies {" "$d/new2.txt")" = 2 ] && grep -q "^Sequence: 7" "$d/new2.txt"
    check $? "a 2015 decoder reads a v2 frame (KinectBody with 25 joints); protoc reads the rest"
    printf 'CommandType: KinectBody\nKinectBody { %s SkeletonTransforms { Rotation { Y: 0.6 W: 0.8 } Time: 2.5 } }\n' \
        "$(for i in 1 2 3 4 5; do printf 'SkeletonTransforms { } '; done)" |
        protoc --proto_path="$proto" --encode=reflecta.legacy.CommandMessage "$proto/legacy.proto" >"$d/old.bin"
    out=$("$TOOL" decode "$d/old.bin")
    echo "2015 message: $out"
    echo "$out" | grep -q "kind=0 legacy=1 bodies=1 face=0 t_us=2500000 elbow_left_state=2 has_rot=1 rot=0.0000,0.6000,0.0000,0.8000"
    check $? "a 2015 KinectBody message decodes into a one-body frame"
else
    echo "skip the protoc checks: protoc (protobuf-compiler) not installed"
fi

live_finish
