#!/usr/bin/env bash
# it_vmc_in: VMC blend shapes no face set has, from senders that are not
# liblo (it_live_vmc_face covers the VRM 0.x, VRM 1.0, ARKit and mixed
# names, and `convert --face arkit` of a VRM-preset take).
# 1. npm osc (tests/node/vmc_send.js, case late) sends a preset, an ARKit
#    name and three names no set has, two of them first mid-take (frames 15
#    and 30), to `record --source vmc:PORT`. The take keeps them as custom
#    channels after the 70 known ones: every frame holds the sent values
#    (float32, the take's 1e-6), 0 before a name's first frame, at the
#    sender's times; the .mocap says where each name begins (FaceChannels
#    records, read by protoc --decode with proto/mocap.proto); the summary
#    names them with their counts, `info` lists them, convert keeps them,
#    and `serve --vmc-out` of the take sends them under their own names
#    (received by npm osc) beside the ARKit names and the VRM presets.
# 2. A raw UDP socket (python) sends hostile names: 5000 bytes long, control
#    characters, a comma, a quote, empty, 40 bytes; then 100000 distinct
#    names. The first 32 plain names are kept, the rest counted exactly
#    (values) and bounded (distinct names: "3072 or more"), with why; the
#    recorder's peak memory is that of a run sending as many values under
#    100 names (not 4 MB more, as storing every name would be).
set -uo pipefail
source "$(dirname "$0")/live_lib.sh"
SRC=${RF_SRC:?RF_SRC not set}
# shellcheck source=node_lib.sh
source "$SRC/tests/node_lib.sh"
d="$live_dir"

# The frame times checked here are the senders' /VMC/Ext/T, which the
# source follows while they stay within 0.5 s of the arrival times
# (source_osc.c): a sender or a recorder the machine's load holds up for
# longer (a burst of catching up, a backlog of 1000-name bundles) moves
# the times. Both run ahead of the load: real-time priority where allowed,
# else a higher one; they mostly sleep, at the sender's pace.

# record_vmc NAME CMD...: records vmc:PORT into NAME.mocap while CMD (with
# PORT in place of @PORT@) sends; the recorder's log in NAME.log, its peak
# memory (kB) in NAME.rss. --idle-stop ends the take once the sender is
# done, long enough that a sender held up mid-stream is not taken for done.
record_vmc() {
    local name=$1 port
    shift
    port=$(live_port)
    /usr/bin/time -f "%M" -o "$d/$name.rss" "${live_prio[@]}" "$RF_BIN" record --source "vmc:127.0.0.1:$port" \
        -o "$d/$name.mocap" --idle-stop 3 --timeout 90 </dev/null 2>"$d/$name.log" &
    local rec=$!
    live_pids+=("$rec")
    wait_for "$d/$name.log" "source vmc:" 30
    "${live_prio[@]}" "${@//@PORT@/$port}"
    check $? "the $name sender sends"
    wait_pid "$rec" 90
    check $? "record --source vmc: exits cleanly ($name)"
}

# ---- 1. names first sent mid-take, from npm osc ----
if node_peers_ready; then
    record_vmc late node "$SRC/tests/node/vmc_send.js" 127.0.0.1 @PORT@ 45 30 late "$d/late.sent"
    take_json "$d/late.mocap" "$d/late.json"
    check $? "convert keeps the custom channels (take JSON)"
    python3 - "$d/late.json" "$d/late.sent" <<'PY'
import json, sys
take = json.load(open(sys.argv[1]))
sent, cur = [], None
for l in open(sys.argv[2]):
    p = l.split()
    if p[0] == "frame":
        cur = {"T": float(p[3]), "blend": {}}
        sent.append(cur)
    else:
        cur["blend"][p[1]] = float(p[2])
errors = []
ch = take["meta"]["face_channels"]
custom = ["MyAvatarTail", "Ears", "Wings_01"]
print("late: %d channels, the last %s; %d frames, %d sent" % (len(ch), ch[70:], len(take["frames"]),
                                                            len(sent)))
if take["meta"]["face_set"] != "mixed" or len(ch) != 73 or ch[70:] != custom:
    errors.append("channels: want the 70 known ones, then %s" % custom)
if len(take["frames"]) != len(sent):
    errors.append("frame count")
as_channel = {"A": "aa", "blink": "blink", "jawOpen": "jawOpen"}
worst, worst_t = 0.0, 0.0
for i, (f, s) in enumerate(zip(take["frames"], sent)):
    w = f["face"]["weights"]
    for name in custom + ["A", "jawOpen", "blink"]:
        want = s["blend"].get(name, 0.0)  # 0 before the name's first frame
        worst = max(worst, abs(w[as_channel.get(name, name)] - want))
    worst_t = max(worst_t, abs(f["t_us"] / 1e3 - (s["T"] - sent[0]["T"]) * 1e3))
    if i == 14 and (w["Ears"] != 0 or w["Wings_01"] != 0):
        errors.append("frame 14 holds a name sent first in frame 15")
print("late: worst value error %.2g, worst time error %.4f ms" % (worst, worst_t))
if worst > 1.5e-6 or worst_t > 0.1:
    errors.append("values or times differ from the sent ones")
for e in errors:
    print("  " + e)
sys.exit(1 if errors else 0)
PY
    check $? "late names: custom channels with the sent values at their times, 0 before"

    grep -h "no set has" "$d/late.log"
    grep -q 'serve: source vmc:.*: 3 blend shape names no set has, kept as custom channels: "MyAvatarTail" (45) "Ears" (30) "Wings_01" (15)$' "$d/late.log"
    check $? "the summary names the three kept names with their value counts"
    "$RF_BIN" info "$d/late.mocap" >"$d/late.info"
    grep -h "^face:" "$d/late.info"
    grep -q "^face: *73 channels, mixed (52 arkit52, 18 vrm, 3 custom: MyAvatarTail Ears Wings_01)$" "$d/late.info" &&
        grep -q "^  Wings_01 " "$d/late.info"
    check $? "info lists the custom channels"
    "$RF_BIN" info --json "$d/late.mocap" | python3 -c '
import json, sys
f = json.load(sys.stdin)["face"]
sys.exit(0 if [c["name"] for c in f if c["set"] == "custom"] == ["MyAvatarTail", "Ears", "Wings_01"]
         and sum(c["set"] == "arkit52" for c in f) == 52 else 1)'
    check $? "info --json gives each channel its set"

    if command -v protoc >/dev/null; then
        protoc --decode=reflecta.mocap.Take -I "$SRC/proto" "$SRC/proto/mocap.proto" \
            <"$d/late.mocap" >"$d/late.txt"
        check $? "protoc --decode reads the take with its FaceChannels records"
        python3 - "$d/late.txt" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
recs = re.findall(r'face_channels_added \{\n  frame: (\d+)\n((?:  names: "[^"]*"\n)+)\}', text)
got = [(int(f), re.findall(r'"([^"]*)"', n)) for f, n in recs]
print("late: FaceChannels records %s; %d frames" % (got, text.count("\nframes {")))
# Each before the first frame that has the name: frame 0, 15, 30 (a frame
# already complete when the name came may be written after the record, so
# a few earlier at most).
want = [(0, ["MyAvatarTail"]), (15, ["Ears"]), (30, ["Wings_01"])]
ok = len(got) == 3 and all(n == wn and wf - 8 <= f <= wf for (f, n), (wf, wn) in zip(got, want))
sys.exit(0 if ok and text.count("\nframes {") == 45 else 1)
PY
        check $? "the records say where each name begins"
    else
        echo "skip protoc: not installed"
    fi

    port=$(live_port)
    # The receiver ends at the end marker sent once serve is done, not after
    # a pause (which a loaded machine can make in the middle of the stream).
    node "$SRC/tests/node/vmc_recv.js" "$port" "$d/out.jsonl" 120 60 >"$d/out.recv" 2>&1 &
    recv=$!
    live_pids+=("$recv")
    wait_for "$d/out.recv" ready 30
    "$RF_BIN" serve --listen none --no-keys --vmc-out "127.0.0.1:$port" --filter none \
        --source "replay:$d/late.mocap" --exit-at-end </dev/null 2>"$d/out.serve"
    check $? "serve --vmc-out replays the take"
    for _ in $(seq 300); do
        kill -0 "$recv" 2>/dev/null || break
        oscsend 127.0.0.1 "$port" /reflecta/end i 1 2>/dev/null
        sleep 0.2
    done
    wait_pid "$recv" 30
    python3 - "$d/out.jsonl" "$d/late.sent" <<'PY'
import json, sys
sent = []
for l in open(sys.argv[2]):
    p = l.split()
    if p[0] == "frame":
        sent.append({})
    else:
        sent[-1][p[1]] = float(p[2])
frames = []
for g in map(json.loads, open(sys.argv[1])):
    if "error" in g:
        sys.exit("the receiver could not parse a datagram: %s" % g)
    if not frames or frames[-1]["tt"] != g["tt"]:
        frames.append({"tt": g["tt"], "blend": {}})
    frames[-1]["blend"].update({m[1]: m[2] for m in g["msgs"] if m[0] == "/VMC/Ext/Blend/Val"})
worst, errors = 0.0, []
for f, s in zip(frames, sent):
    b = f["blend"]
    if not {"A", "jawOpen", "MyAvatarTail", "Ears", "Wings_01"} <= set(b):
        errors.append("a frame without the custom names beside A and jawOpen")
        break
    for n in ("MyAvatarTail", "Ears", "Wings_01"):
        worst = max(worst, abs(b[n] - s.get(n, 0.0)))
    # The preset from the take's aa and jawOpen (both open the mouth).
    worst = max(worst, abs(b["A"] - max(s["A"], s["jawOpen"])))
print("VMC out: %d frames (%d in the take), custom names and A within %.2g" % (len(frames), len(sent), worst))
if len(frames) != len(sent) or worst > 2e-6:
    errors.append("frames or values")
for e in errors:
    print("  " + e)
sys.exit(1 if errors else 0)
PY
    check $? "VMC out sends the custom channels under their own names"
else
    echo "skip 1: node or the npm packages of tests/node (scripts/deps.sh --test) are missing"
fi

# ---- 2. hostile names from a raw UDP socket ----
cat >"$d/hostile.py" <<'PY'
# hostile.py PORT CASE LOG: OSC bundles by hand over a raw UDP socket.
# Frame 0 has the hostile names, then 100 frames of 1000 names each:
# distinct (CASE many) or 100 names again and again (CASE same); every
# frame also jawOpen, its /VMC/Ext/T (10 s + i * 20 ms) and Apply. LOG
# gets "frame I T" and "blend NAME VALUE" for the names a test checks.
import socket, struct, sys, time
port, case, log = int(sys.argv[1]), sys.argv[2], open(sys.argv[3], "w")
def s(b):
    b = b + b"\0"
    return b + b"\0" * (-len(b) % 4)
def msg(addr, types, *args):
    out = s(addr) + s(b"," + types)
    for t, a in zip(types.decode(), args):
        out += s(a) if t == "s" else struct.pack(">f", a)
    return out
def bundle(msgs):
    return b"#bundle\0" + struct.pack(">Q", 1) + b"".join(struct.pack(">I", len(m)) + m for m in msgs)
def f32(v):
    return struct.unpack(">f", struct.pack(">f", v))[0]
hostile = [b"x" * 5000, b"\x01\x1b[31mred", b"a,b", b'say "hi"', b"", b"L" * 40, b"K" * 39]
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
start = time.monotonic()
for i in range(101):
    time.sleep(max(0.0, start + i * 0.02 - time.monotonic()))  # on time, as T says
    T = f32(10 + i * 0.02)
    v = f32(0.001 * i)
    names = hostile if i == 0 else [b"n%06d" % (k if case == "many" else k % 100)
                                    for k in range((i - 1) * 1000, i * 1000)]
    ms = [msg(b"/VMC/Ext/T", b"f", T), msg(b"/VMC/Ext/Blend/Val", b"sf", b"jawOpen", v)]
    ms += [msg(b"/VMC/Ext/Blend/Val", b"sf", n, v) for n in names]
    ms.append(msg(b"/VMC/Ext/Blend/Apply", b""))
    sock.sendto(bundle(ms), ("127.0.0.1", port))
    print("frame %d %.9g" % (i, T), file=log)
    print("blend jawOpen %.9g" % v, file=log)
PY
record_vmc many python3 "$d/hostile.py" @PORT@ many "$d/many.sent"
record_vmc same python3 "$d/hostile.py" @PORT@ same "$d/same.sent"
take_json "$d/many.mocap" "$d/many.json"
grep -h "no set has" "$d/many.log" | cut -c1-400
python3 - "$d" <<'PY'
import json, re, sys
d = sys.argv[1]
errors = []
take = json.load(open(d + "/many.json"))
ch = take["meta"]["face_channels"]
want = ["K" * 39] + ["n%06d" % k for k in range(31)]
print("many: %d channels, custom %s ... %s; %d frames" % (len(ch), ch[70:72], ch[-1],
                                                         len(take["frames"])))
if ch[70:] != want:
    errors.append("the kept names are not the 39-byte one and the first 31 plain ones")
frames = take["frames"]
if len(frames) != 101:
    errors.append("%d frames, 101 sent" % len(frames))
# Values and times: jawOpen and the kept names hold the frame's value.
for i, f in enumerate(frames):
    w = f["face"]["weights"]
    v = 0.001 * i
    if abs(w["jawOpen"] - v) > 1.5e-6 or abs(f["t_us"] - i * 20000) > 100:
        errors.append("frame %d: jawOpen %g at %d us" % (i, w["jawOpen"], f["t_us"]))
        break
    if i == 0 and w["K" * 39] != 0.0:
        errors.append("frame 0: the 39-byte name %g" % w["K" * 39])
    if i == 1 and any(abs(w[n] - v) > 1.5e-6 for n in want[1:]):
        errors.append("frame 1: the kept names do not hold the sent value")
# The summary: every value not recorded counted, the distinct names to the
# bound, and why.
log = open(d + "/many.log").read()
m = re.search(r"(\d+) blend values with (\d+)( or more)? unknown names, not recorded "
              r"\((\d+) over the 32 kept, (\d+) over 39 bytes, (\d+) not plain text\)", log)
kept_values = 1 + 31  # the 39-byte name once, 31 n-names once
sent_values = 7 + 100 * 1000
if not m:
    errors.append("no count of the names not recorded in the summary")
else:
    values, names, more, limit, long_, plain = m.groups()
    print("many: %s values not recorded (%d sent less %d kept), %s%s names; %s over the limit, "
          "%s long, %s not plain" % (values, sent_values, kept_values, names, more or "", limit,
                                     long_, plain))
    if int(values) != sent_values - kept_values or int(names) != 3072 or not more:
        errors.append("counts")
    if (int(long_), int(plain)) != (2, 4) or int(limit) != 3072 - 6:
        errors.append("reasons")
if "\x1b" in log or "\x01" in log or "x" * 100 in log:
    errors.append("a hostile name reached the log as it is")
if '"?\x1b' in log:
    errors.append("control characters")
# Memory: as much as the run that sent as many values under 100 names.
rss = {k: int(open("%s/%s.rss" % (d, k)).read().split()[-1]) for k in ("many", "same")}
print("peak memory: %d kB with 100000 distinct names, %d kB with 100 (%+d kB)"
      % (rss["many"], rss["same"], rss["many"] - rss["same"]))
if rss["many"] - rss["same"] > 2048:
    errors.append("memory grows with the names sent")
for e in errors:
    print("  " + e)
sys.exit(1 if errors else 0)
PY
check $? "hostile names: 32 kept, the rest counted and bounded, memory flat"
grep -q '"x\{39\}" (1)' "$d/many.log" && grep -q '"??\[31mred" (1)' "$d/many.log" &&
    ! grep -q 'x\{40\}' "$d/many.log"
check $? "the summary shows hostile names cut and made printable"

live_finish
