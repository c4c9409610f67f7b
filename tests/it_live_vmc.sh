#!/usr/bin/env bash
# it_live_vmc: VMC protocol both ways.
#  1. `serve --vmc-out` to liblo's oscdump: the addresses, the argument types
#     and every frame (its bundles share a time tag: OK, T, Root/Pos, every
#     mapped bone, the ARKit and VRM blend values, Apply).
#  2. A VMC sender written with liblo (live_tool vmc-send) feeds `vmc:PORT`;
#     the recorded take matches what was sent (local poses recovered from
#     the take's absolute joints, blend values).
#  3. A real position-only capture replayed through `serve --vmc-out` into
#     `record --source vmc:`: FK of the bones that went over the wire
#     reproduces the captured joints (the live bone solve), and the avatar
#     stands on the floor; with --vmc-mirror, the captured joints mirrored.
set -uo pipefail
source "$(dirname "$0")/live_lib.sh"
d="$live_dir"

# ---- 1. VMC out, received by oscdump ----
if command -v oscdump >/dev/null; then
    port=$(live_port)
    # In a network namespace of our own, oscdump's any-address socket can
    # only ever see loopback; without the privilege, it runs as it is.
    ns=()
    if unshare -n true 2>/dev/null; then ns=(unshare -n); fi
    # oscdump is ready when a probe sent to it comes out, and it has printed
    # everything serve sent when a last message sent after serve exited
    # does (one socket, on loopback, in order): no fixed sleeps. oscdump
    # runs ahead of the load (live_prio), lest its socket's buffer overflow.
    cat >"$d/part1.sh" <<EOS
[ ${#ns[@]} = 0 ] || ip link set lo up
${live_prio[*]} timeout 120 oscdump -L $port >'$d/dump.txt' 2>'$d/oscdump.err' &
dump=\$!
seen() { # seen ADDRESS: oscsend to oscdump until it prints ADDRESS (60 s at most)
    for i in \$(seq 600); do
        oscsend 127.0.0.1 $port "\$1" i \$i 2>/dev/null
        grep -q " \$1 " '$d/dump.txt' && return 0
        sleep 0.1
    done
    echo "oscdump never printed \$1"; return 1
}
seen /reflecta/probe
'$RF_BIN' serve --listen none --duration 2 --vmc-out 127.0.0.1:$port --no-keys \
    </dev/null 2>'$d/vmcout.log'
seen /reflecta/end
kill \$dump 2>/dev/null || true
wait \$dump 2>/dev/null || true
EOS
    "${ns[@]}" bash "$d/part1.sh"
    frames=$(sed -n 's/.*VMC out: \([0-9]*\) frames in.*/\1/p' "$d/vmcout.log")
    echo "server sent ${frames:-?} frames; oscdump printed $(wc -l <"$d/dump.txt") messages"
    python3 - "$d/dump.txt" "${frames:-0}" <<'EOF'
import math, sys
# Without the test's own probes and end marker (from oscsend, not in bundles).
lines = [l.rstrip("\n") for l in open(sys.argv[1]) if l.strip() and " /reflecta/" not in l]
sent = int(sys.argv[2])
types = {"/VMC/Ext/OK": "iiii", "/VMC/Ext/T": "f", "/VMC/Ext/Root/Pos": "sfffffff",
         "/VMC/Ext/Bone/Pos": "sfffffff", "/VMC/Ext/Blend/Val": "sf", "/VMC/Ext/Blend/Apply": ""}
side = ["Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"]
side += [f + p for f in ("Thumb", "Index", "Middle", "Ring", "Little")
         for p in ("Proximal", "Intermediate", "Distal")]
# Every bone of the Mecanim rig: all HumanBodyBones but the eyes, the jaw
# and UpperChest.
mapped = {"Hips", "Spine", "Chest", "Neck", "Head"} | {s + b for s in ("Left", "Right")
                                                       for b in side}
errors = []
groups = []  # consecutive messages sharing one time tag: a frame, over several bundles
for l in lines:
    parts = l.split(" ")
    tt, addr, ty = parts[0], parts[1], parts[2] if len(parts) > 2 else ""
    if addr not in types:
        errors.append("unknown address " + addr)
        continue
    if ty != types[addr]:
        errors.append("%s has types '%s', expected '%s'" % (addr, ty, types[addr]))
    if not groups or groups[-1][0] != tt:
        groups.append((tt, []))
    groups[-1][1].append((addr, parts[3:]))
for tt, msgs in groups:
    addrs = [a for a, _ in msgs]
    if addrs[0] != "/VMC/Ext/OK" or addrs[1] != "/VMC/Ext/T" or addrs[2] != "/VMC/Ext/Root/Pos" \
            or addrs[-1] != "/VMC/Ext/Blend/Apply" or addrs.count("/VMC/Ext/OK") != 1:
        errors.append("bundle %s is not OK, T, Root, ..., Apply" % tt)
        continue
    bones = [args[0].strip('"') for a, args in msgs if a == "/VMC/Ext/Bone/Pos"]
    if set(bones) != mapped or len(bones) != len(mapped):
        errors.append("bundle %s bones %s" % (tt, sorted(set(bones) ^ mapped)))
    for a, args in msgs:
        if a == "/VMC/Ext/Bone/Pos":
            q = [float(x) for x in args[4:8]]
            if abs(math.sqrt(sum(x * x for x in q)) - 1) > 1e-3:
                errors.append("bone %s quaternion not unit" % args[0])
    blends = [args[0].strip('"') for a, args in msgs if a == "/VMC/Ext/Blend/Val"]
    # Kinect's 17 units as 19 ARKit names, and the 17 VRM 0.x presets.
    if len(blends) != 36 or "jawOpen" not in blends or "A" not in blends:
        errors.append("bundle %s has %d blend values" % (tt, len(blends)))
    first_blend = addrs.index("/VMC/Ext/Blend/Val") if blends else len(addrs) - 1
    if any(a == "/VMC/Ext/Bone/Pos" for a in addrs[first_blend:]):
        errors.append("bundle %s: a bone after the blend values" % tt)
print("oscdump: %d messages in %d frames, server sent %d" % (len(lines), len(groups), sent))
if len(groups) != sent or sent < 59 or sent > 61:
    errors.append("%d frames received, %d sent (expected 60 +/- 1)" % (len(groups), sent))
for e in errors[:10]:
    print("  " + e)
sys.exit(1 if errors else 0)
EOF
    check $? "VMC out: oscdump sees one well-formed bundle a frame"
else
    echo "skip part 1: oscdump (liblo-tools) not installed"
fi

# ---- 2. VMC in: a liblo sender feeds vmc:PORT, the take matches ----
port=$(live_port)
# --idle-stop ends the take once the sender is done: long enough that a
# sender the machine's load holds up mid-stream is not taken for done.
"$RF_BIN" record --source "vmc:127.0.0.1:$port" -o "$d/vmc.mocap" --idle-stop 3 --timeout 60 \
    </dev/null 2>"$d/vmcin.log" &
rec=$!
live_pids+=("$rec")
wait_for "$d/vmcin.log" "source vmc:" 30
"$TOOL" vmc-send 127.0.0.1 "$port" 60 "$d/sent.txt"
wait_pid "$rec" 60
check $? "record --source vmc: exits cleanly"
cat "$d/vmcin.log"
take_json "$d/vmc.mocap" "$d/vmc.json"
python3 - "$d/vmc.json" "$d/sent.txt" <<'EOF'
import json, math, sys
take = json.load(open(sys.argv[1]))
frames_sent, cur = [], None
for l in open(sys.argv[2]):
    p = l.split()
    if p[0] == "frame":
        cur = {"bones": {}, "blend": {}}
        frames_sent.append(cur)
    elif p[0] == "root":
        cur["root"] = [float(x) for x in p[1:]]
    elif p[0] == "bone":
        cur["bones"][p[1]] = [float(x) for x in p[2:]]
    else:
        cur["blend"][p[1]] = float(p[2])

def qmul(a, b):
    ax, ay, az, aw = a; bx, by, bz, bw = b
    return [aw*bx + ax*bw + ay*bz - az*by, aw*by - ax*bz + ay*bw + az*bx,
            aw*bz + ax*by - ay*bx + az*bw, aw*bw - ax*bx - ay*by - az*bz]
def qinv(q): return [-q[0], -q[1], -q[2], q[3]]
def rot(q, v):
    r = qmul(qmul(q, [v[0], v[1], v[2], 0]), qinv(q))
    return r[:3]
def unity_q(q): return [-q[0], -q[1], q[2], q[3]]
def unity_v(v): return [v[0], v[1], -v[2]]

names = [j["name"] for j in take["meta"]["joints"]]
parents = [j["parent"] for j in take["meta"]["joints"]]
errors = []
if len(take["frames"]) != len(frames_sent):
    errors.append("%d frames recorded, %d sent" % (len(take["frames"]), len(frames_sent)))
worst_q = worst_p = worst_w = 0.0
for f, sent in zip(take["frames"], frames_sent):
    joints = f["bodies"][0]["joints"]
    def world(i):
        while i >= 0 and joints[i]["rot"] is None:
            i = parents[i]
        return (joints[i]["pos"], joints[i]["rot"]) if i >= 0 else ([0, 0, 0], [0, 0, 0, 1])
    for bone, v in sent["bones"].items():
        i = names.index(bone)
        if joints[i]["rot"] is None:
            errors.append("bone %s has no rotation" % bone)
            continue
        ppos, prot = world(parents[i])
        local = unity_q(qmul(qinv(prot), joints[i]["rot"]))
        want = v[3:7]
        d = min(max(abs(a - b) for a, b in zip(local, want)),
                max(abs(a + b) for a, b in zip(local, want)))
        worst_q = max(worst_q, d)
        lp = unity_v(rot(qinv(prot), [a - b for a, b in zip(joints[i]["pos"], ppos)]))
        worst_p = max(worst_p, max(abs(a - b) for a, b in zip(lp, v[0:3])))
    for k, v in sent["blend"].items():
        got = f["face"]["weights"][k] if f.get("face") else None
        if got is None:
            errors.append("no blend value %s" % k)
        else:
            worst_w = max(worst_w, abs(got - v))
print("vmc in: %d frames; worst local rotation error %.2g, position %.2g m, blend %.2g"
      % (len(take["frames"]), worst_q, worst_p, worst_w))
if worst_q > 1e-4 or worst_p > 1e-4 or worst_w > 1e-5:
    errors.append("values differ from what was sent")
for e in errors[:10]:
    print("  " + e)
sys.exit(1 if errors else 0)
EOF
check $? "VMC in: the recorded take matches what the liblo sender sent"

# ---- 3. A capture -> serve --vmc-out -> record --source vmc: ----
# As the performer moves, and mirrored (--vmc-mirror: their left drives the
# avatar's right, x reflected).
ges="$RF_TEST_DATA/Ges01_wavehand.csv"
take_json "$ges" "$d/ges.json"
for mode in plain mirror; do
port=$(live_port)
"$RF_BIN" record --source "vmc:127.0.0.1:$port" -o "$d/loop.$mode.mocap" --idle-stop 3 \
    --timeout 90 </dev/null 2>"$d/loopin.log" &
rec=$!
live_pids+=("$rec")
wait_for "$d/loopin.log" "source vmc:" 30
mirror=()
[ $mode = mirror ] && mirror=(--vmc-mirror)
# A frame leaves serve in several bundles, and the receiver ends a frame
# after 100 ms without a message (source_osc.c): a sender held up that
# long between two bundles of a frame, as on a loaded machine, makes two
# frames of one. The sender runs ahead of the load (real-time priority
# where allowed, else a higher one): it mostly sleeps, at the capture's pace.
"${live_prio[@]}" "$RF_BIN" serve --source "replay:$ges" --exit-at-end --listen none --filter none \
    --vmc-out "127.0.0.1:$port" "${mirror[@]}" --no-keys </dev/null 2>"$d/loopout.log"
check $? "serve replays the capture to VMC ($mode)"
wait_pid "$rec" 60
check $? "record --source vmc: exits cleanly"
take_json "$d/loop.$mode.mocap" "$d/loop.json"
python3 - "$d/loop.json" "$d/ges.json" $mode <<'EOF'
import json, math, sys
got, ref = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
mirror = sys.argv[3] == "mirror"
# The Kinect joint at each HumanBodyBones bone's origin.
at = {"Hips": "SpineBase", "Chest": "SpineMid", "Neck": "SpineShoulder", "Head": "Neck"}
for s in ("Left", "Right"):
    for b, j in (("UpperArm", "Shoulder"), ("LowerArm", "Elbow"), ("Hand", "Wrist"),
                 ("UpperLeg", "Hip"), ("LowerLeg", "Knee"), ("Foot", "Ankle"), ("Toes", "Foot")):
        at[s + b] = j + s
gn = [j["name"] for j in got["meta"]["joints"]]
rn = [j["name"] for j in ref["meta"]["joints"]]
gf = [f for f in got["frames"] if f.get("bodies")]
rf = [f for f in ref["frames"] if f.get("bodies")]
errors = []
print("vmc loop: %d frames captured, %d received" % (len(rf), len(gf)))
if len(gf) != len(rf):
    errors.append("%d frames received, %d replayed" % (len(gf), len(rf)))
# The receiver's frame is the capture's, up to where the hips were placed:
# one translation for the whole take.
pairs = []
for g, r in zip(gf, rf):
    gj, rj = g["bodies"][0]["joints"], r["bodies"][0]["joints"]
    for bone, joint in at.items():
        if mirror:
            joint = joint.replace("Left", "@").replace("Right", "Left").replace("@", "Right")
        a, b = rj[rn.index(joint)], gj[gn.index(bone)]
        if a["state"] == "Tracked":
            p = a["pos"]
            pairs.append(([-p[0], p[1], p[2]] if mirror else p, b["pos"]))
shift = [sum(b[i] - a[i] for a, b in pairs) / len(pairs) for i in range(3)]
err = sorted(math.dist([a[i] + shift[i] for i in range(3)], b) for a, b in pairs)
mean, p95 = sum(err) / len(err), err[int(0.95 * (len(err) - 1))]
print("%s: FK of the received bones against %d tracked joints: mean %.1f mm, p95 %.1f mm"
      % (sys.argv[3], len(err), mean * 1e3, p95 * 1e3))
if mean > 0.02 or p95 > 0.05:
    errors.append("the received pose does not reproduce the capture")
# Feet on the floor: the lowest toe over the take within 10 cm of y = 0.
toes = [min(f["bodies"][0]["joints"][gn.index(t)]["pos"][1] for t in ("LeftToes", "RightToes"))
        for f in gf]
hips = max(f["bodies"][0]["joints"][gn.index("Hips")]["pos"][1] for f in gf)
print("lowest toe %.3f m, highest hips %.3f m" % (min(toes), hips))
if abs(min(toes)) > 0.10:
    errors.append("the avatar does not stand on the floor")
for e in errors:
    print("  " + e)
sys.exit(1 if errors else 0)
EOF
check $? "VMC out ($mode) from a position-only capture: FK reproduces the captured joints"
done

live_finish
