"""blender_fk.py - checks Reflecta's BVH export with Blender as the peer.

Two roles in one file (no numpy: Debian's Blender 3.4 Python has none).

Inside Blender, dump the world head of every pose bone, frame by frame:

    blender -b --factory-startup --python blender_fk.py -- dump LIST

  LIST has one job a line: "BVH OUT SCALE [FRAMES]". SCALE is metres per
  file unit (0.01 for centimetres); FRAMES is "all" (default) or a comma
  list of 0-based frame indices. OUT gets the positions in metres, in the
  BVH file's own axes (Blender's Z-up import is undone), in the dump format
  below. Blender 3.4's BVH importer opens files with mode 'rU', which
  Python 3.11 refuses: open() is wrapped to drop the 'U' (REFERENCE 4).

With plain python3, compare:

    python3 blender_fk.py check INPUT FORMAT BODY RIG FPS BLENDER_DUMP OURS_DUMP [MEAN P95]
        INPUT: the capture (FORMAT csv = KinectReader, ntu = NTU .skeleton);
        BODY: 0-based body in order of first appearance; RIG: kinect,
        mecanim or mixamo; FPS: the BVH's rate. Aligns the input's tracked
        joints (interpolated to the BVH frame times) to Blender's positions
        with one rigid transform for the whole take (Horn's quaternion
        method), prints mean / p95 / max, and the largest distance between
        Blender's and our own FK (OURS_DUMP, same format). Exit 1 when
        mean > MEAN cm (default 2), p95 > P95 cm (default 5) or Blender and
        ours differ by > 0.1 mm.
    python3 blender_fk.py same A_DUMP B_DUMP TOL
        Blender shows the same pose for both dumps (every bone within TOL m).
    python3 blender_fk.py channels A.bvh B.bvh TOL
        Same hierarchy and every motion channel within TOL.

Dump format: line 1 "frames F bones B", line 2 the B bone names, then one
line per dumped frame: its 0-based index and 3 B coordinates.
"""
import math
import sys

# ---- the dump format ----


def write_dump(path, names, rows):
    with open(path, "w") as f:
        f.write("frames %d bones %d\n" % (len(rows), len(names)))
        f.write(" ".join(names) + "\n")
        for idx, pts in rows:
            f.write(str(idx) + " " + " ".join("%.7f %.7f %.7f" % p for p in pts) + "\n")


def read_dump(path):
    with open(path) as f:
        head = f.readline().split()
        names = f.readline().split()
        rows = {}
        for line in f:
            v = line.split()
            if not v:
                continue
            c = [float(x) for x in v[1:]]
            rows[int(v[0])] = [tuple(c[3 * i:3 * i + 3]) for i in range(len(names))]
    assert int(head[3]) == len(names)
    return names, rows


# ---- inside Blender ----


def blender_dump(list_path):
    import builtins

    import bpy

    real_open = builtins.open

    def open_without_u(file, mode="r", *args, **kwargs):
        if isinstance(mode, str):
            mode = mode.replace("U", "")
        return real_open(file, mode, *args, **kwargs)

    builtins.open = open_without_u
    jobs = [l.split() for l in real_open(list_path) if l.strip()]
    scene = bpy.context.scene
    for job in jobs:
        bvh, out, scale = job[0], job[1], float(job[2])
        which = job[3] if len(job) > 3 else "all"
        for ob in list(bpy.data.objects):
            bpy.data.objects.remove(ob, do_unlink=True)
        for act in list(bpy.data.actions):
            bpy.data.actions.remove(act)
        bpy.ops.import_anim.bvh(filepath=bvh, global_scale=scale, frame_start=1,
                                use_fps_scale=False, update_scene_fps=False,
                                update_scene_duration=False, rotate_mode="NATIVE",
                                axis_forward="-Z", axis_up="Y")
        ob = bpy.context.object
        frames = 0
        with real_open(bvh) as f:
            for line in f:
                if line.startswith("Frames:"):
                    frames = int(line.split()[1])
                    break
        idx = range(frames) if which == "all" else [int(x) for x in which.split(",")]
        names = [pb.name for pb in ob.pose.bones]
        rows = []
        mw = ob.matrix_world
        for k in idx:
            scene.frame_set(k + 1)
            pts = []
            for pb in ob.pose.bones:
                p = mw @ pb.head
                pts.append((p.x, p.z, -p.y))  # Blender Z-up back to the BVH's Y-up
            rows.append((k, pts))
        write_dump(out, names, rows)
        print("dumped %s: %d frames, %d bones" % (bvh, len(rows), len(names)))


# ---- captures ----

KINECT = ["SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft",
          "HandLeft", "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft",
          "KneeLeft", "AnkleLeft", "FootLeft", "HipRight", "KneeRight", "AnkleRight",
          "FootRight", "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight",
          "ThumbRight"]

# The bone whose head sits on each Kinect joint (the correspondence of
# skeleton.h, written out independently here).
SIDE = {"mecanim": {"Shoulder": "UpperArm", "Elbow": "LowerArm", "Wrist": "Hand",
                    "Hand": "MiddleProximal", "Hip": "UpperLeg", "Knee": "LowerLeg",
                    "Ankle": "Foot", "Foot": "Toes"},
        "mixamo": {"Shoulder": "Arm", "Elbow": "ForeArm", "Wrist": "Hand",
                   "Hand": "HandMiddle1", "Hip": "UpLeg", "Knee": "Leg", "Ankle": "Foot",
                   "Foot": "ToeBase"}}
CENTRE = {"mecanim": {"SpineBase": "Hips", "SpineMid": "Chest", "SpineShoulder": "Neck",
                      "Neck": "Head"},
          "mixamo": {"SpineBase": "mixamorig:Hips", "SpineMid": "mixamorig:Spine1",
                     "SpineShoulder": "mixamorig:Neck", "Neck": "mixamorig:Head"}}


def bone_for(rig, joint):
    if rig == "kinect":
        return joint
    if joint in CENTRE[rig]:
        return CENTRE[rig][joint]
    for side in ("Left", "Right"):
        if joint.endswith(side) and joint[:-len(side)] in SIDE[rig]:
            name = side + SIDE[rig][joint[:-len(side)]]
            return "mixamorig:" + name if rig == "mixamo" else name
    return None


def read_csv(path):
    """KinectReader CSV: [(t_s, {body: [(x, y, z, state)] * 25})]."""
    frames, t0 = [], None
    for line in open(path):
        v = line.strip().rstrip(",").split(",")
        if len(v) < 101:
            continue
        ticks = int(v[0])
        t0 = ticks if t0 is None else t0
        us = (ticks - t0 + 5) // 10
        j = [(float(v[1 + 4 * k]), float(v[2 + 4 * k]), float(v[3 + 4 * k]), int(v[4 + 4 * k]))
             for k in range(25)]
        frames.append((us * 1e-6, {0: j}))
    return frames


def read_ntu(path):
    """NTU RGB+D .skeleton: bodies keyed by order of first appearance."""
    tok = open(path).read().split()
    pos, order = 0, {}

    def nxt():
        nonlocal pos
        pos += 1
        return tok[pos - 1]

    frames = []
    for fi in range(int(nxt())):
        bodies = {}
        for _ in range(int(nxt())):
            bid = nxt()
            for _ in range(9):
                nxt()
            joints = []
            for _ in range(int(nxt())):
                v = [nxt() for _ in range(12)]
                joints.append((float(v[0]), float(v[1]), float(v[2]), int(v[11])))
            order.setdefault(bid, len(order))
            bodies[order[bid]] = joints
        frames.append((((fi * 100000 + 1) // 3) * 1e-6, bodies))
    return frames


def input_at(frames, body, joint, t, max_gap=0.05):
    """The joint's position at time t, linear between the two frames around
    it when both have it tracked and are not a dropped frame apart."""
    lo, hi = 0, len(frames) - 1
    if t < frames[0][0] - 1e-6 or t > frames[-1][0] + 1e-6:
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if frames[mid][0] <= t:
            lo = mid
        else:
            hi = mid
    a, b = frames[lo], frames[hi]
    for fr in (a, b):
        if body not in fr[1] or fr[1][body][joint][3] != 2:
            return None
    if abs(t - a[0]) < 1e-6:
        return a[1][body][joint][:3]
    if abs(t - b[0]) < 1e-6:
        return b[1][body][joint][:3]
    if b[0] - a[0] > max_gap:
        return None
    u = (t - a[0]) / (b[0] - a[0])
    pa, pb = a[1][body][joint], b[1][body][joint]
    return tuple(pa[i] + u * (pb[i] - pa[i]) for i in range(3))


# ---- rigid alignment (Horn 1987) ----


def jacobi4(a):
    v = [[float(i == j) for j in range(4)] for i in range(4)]
    for _ in range(64):
        off = sum(a[p][q] ** 2 for p in range(4) for q in range(p + 1, 4))
        if off < 1e-30:
            break
        for p in range(4):
            for q in range(p + 1, 4):
                if abs(a[p][q]) < 1e-300:
                    continue
                th = (a[q][q] - a[p][p]) / (2 * a[p][q])
                t = (1 if th >= 0 else -1) / (abs(th) + math.sqrt(th * th + 1))
                c = 1 / math.sqrt(t * t + 1)
                s = t * c
                for k in range(4):
                    kp, kq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * kp - s * kq, s * kp + c * kq
                for k in range(4):
                    pk, qk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * pk - s * qk, s * pk + c * qk
                for k in range(4):
                    kp, kq = v[k][p], v[k][q]
                    v[k][p], v[k][q] = c * kp - s * kq, s * kp + c * kq
    return [a[i][i] for i in range(4)], v


def rigid_fit(src, dst):
    """Rotation matrix R and translation t minimizing sum |R src + t - dst|^2."""
    n = len(src)
    cs = [sum(p[i] for p in src) / n for i in range(3)]
    cd = [sum(p[i] for p in dst) / n for i in range(3)]
    s = [[0.0] * 3 for _ in range(3)]
    for p, q in zip(src, dst):
        a = [p[i] - cs[i] for i in range(3)]
        b = [q[i] - cd[i] for i in range(3)]
        for r in range(3):
            for c in range(3):
                s[r][c] += a[r] * b[c]
    (xx, xy, xz), (yx, yy, yz), (zx, zy, zz) = s
    nm = [[xx + yy + zz, yz - zy, zx - xz, xy - yx],
          [yz - zy, xx - yy - zz, xy + yx, zx + xz],
          [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
          [xy - yx, zx + xz, yz + zy, -xx - yy + zz]]
    d, v = jacobi4(nm)
    k = max(range(4), key=lambda i: d[i])
    w, x, y, z = (v[i][k] for i in range(4))
    rot = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
           [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
           [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    t = [cd[r] - sum(rot[r][c] * cs[c] for c in range(3)) for r in range(3)]
    return rot, t


def apply(rot, t, p):
    return tuple(sum(rot[r][c] * p[c] for c in range(3)) + t[r] for r in range(3))


def dist(a, b):
    return math.sqrt(sum((a[i] - b[i]) ** 2 for i in range(3)))


def percentile(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(math.ceil(q * len(v))) - 1)] if v else float("nan")


# ---- checks ----


def check(args):
    inp, fmt, body, rig, fps, bl_path, ours_path = args[:7]
    body, fps = int(body), float(fps)
    max_mean = float(args[7]) / 100 if len(args) > 7 else 0.02
    max_p95 = float(args[8]) / 100 if len(args) > 8 else 0.05
    frames = read_csv(inp) if fmt == "csv" else read_ntu(inp)
    names, bl = read_dump(bl_path)
    onames, ours = read_dump(ours_path)
    t0 = frames[0][0]
    src, dst = [], []
    for k in sorted(bl):
        t = t0 + k / fps
        for j, jn in enumerate(KINECT):
            bn = bone_for(rig, jn)
            if bn not in names:
                continue
            p = input_at(frames, body, j, t)
            if p is not None:
                src.append(p)
                dst.append(bl[k][names.index(bn)])
    if len(src) < 10:
        print("FAIL %s: only %d tracked joint samples to compare" % (inp, len(src)))
        return 1
    rot, t = rigid_fit(src, dst)
    err = [dist(apply(rot, t, p), q) for p, q in zip(src, dst)]
    mean = sum(err) / len(err)
    p95 = percentile(err, 0.95)
    # Blender against our own FK of the written file, every bone, every frame.
    worst = 0.0
    for k in bl:
        for i, bn in enumerate(names):
            worst = max(worst, dist(bl[k][i], ours[k][onames.index(bn)]))
    ok = mean <= max_mean and p95 <= max_p95 and worst <= 1e-4
    print("%s %-34s body %d rig %-7s samples %6d  mean %.2f cm  p95 %.2f cm  max %.2f cm  "
          "blender-vs-ours %.4f mm" % ("ok  " if ok else "FAIL", inp.split("/")[-1], body + 1,
                                      rig, len(err), mean * 100, p95 * 100, max(err) * 100,
                                      worst * 1000))
    return 0 if ok else 1


def same(args):
    a_path, b_path, tol = args[0], args[1], float(args[2])
    an, a = read_dump(a_path)
    bn, b = read_dump(b_path)
    if an != bn or sorted(a) != sorted(b):
        print("FAIL: different bones or frames")
        return 1
    worst = max(dist(a[k][i], b[k][i]) for k in a for i in range(len(an)))
    print("%s same pose at %d frames: largest difference %.3g m" %
          ("ok  " if worst <= tol else "FAIL", len(a), worst))
    return 0 if worst <= tol else 1


def bvh_values(path):
    text = open(path).read().split("MOTION")
    hier = [l.split() for l in text[0].splitlines() if l.strip()]
    lines = text[1].strip().splitlines()
    frames = int(lines[0].split()[1])
    ftime = float(lines[1].split()[2])
    motion = [[float(x) for x in l.split()] for l in lines[2:2 + frames]]
    return hier, frames, ftime, motion


def channels(args):
    a, b, tol = args[0], args[1], float(args[2])
    ha, fa, ta, ma = bvh_values(a)
    hb, fb, tb, mb = bvh_values(b)
    if [h[0] for h in ha] != [h[0] for h in hb] or fa != fb or abs(ta - tb) > 1e-9:
        print("FAIL: hierarchy, frame count or frame time differ")
        return 1
    worst = 0.0
    for x, y in zip(ha, hb):
        if x[0] == "OFFSET":
            worst = max(worst, max(abs(float(p) - float(q)) for p, q in zip(x[1:], y[1:])))
        elif x != y:
            print("FAIL: %s != %s" % (" ".join(x), " ".join(y)))
            return 1
    for ra, rb in zip(ma, mb):
        if len(ra) != len(rb):
            print("FAIL: rows of different lengths")
            return 1
        worst = max(worst, max(abs(p - q) for p, q in zip(ra, rb)))
    ok = worst <= tol
    print("%s %d frames x %d channels: largest difference %.3g" %
          ("ok  " if ok else "FAIL", fa, len(ma[0]) if ma else 0, worst))
    return 0 if ok else 1


def main(argv):
    if "--" in argv:
        argv = argv[argv.index("--") + 1:]
    else:
        argv = argv[1:]
    cmd, args = argv[0], argv[1:]
    if cmd == "dump":
        blender_dump(args[0])
        return 0
    return {"check": check, "same": same, "channels": channels}[cmd](args)


if __name__ == "__main__":
    rc = main(sys.argv)
    if "bpy" not in sys.modules:
        sys.exit(rc)
