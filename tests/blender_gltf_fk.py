"""blender_gltf_fk.py - checks Reflecta's glTF export with Blender as the peer.

Three roles in one file (no numpy outside Blender: plain python3 checks).

Inside Blender, import each glTF and dump every armature's pose-bone heads
frame by frame, and the shape-key values of the face:

    blender -b --factory-startup --python blender_gltf_fk.py -- dump LIST

  LIST has one job a line: "GLTF PREFIX FPS". The scene runs at FPS, so
  Blender frame k is time k / FPS (its glTF importer puts a key at time t
  on frame t * FPS). For the armature of body N (the object named "BodyN")
  PREFIX.bodyN.bl gets the world head of every pose bone at every whole
  frame of its action, in metres in glTF's own axes (Blender's Z-up
  import undone), in the dump format of tests/blender_fk.py; a mesh with
  shape keys writes PREFIX.shapes: the key names, then per frame its index
  and every key's value. Blender 3.4's importer uses numpy.bool, gone from
  numpy 1.24: it is set back to bool first (REFERENCE 4).

Beside each PREFIX.bodyN.bl, PREFIX.bodyN.blq gets every pose bone's world
rotation (x y z w, Blender's axes) at the same frames.

With plain python3, our own reading of the same file:

    python3 blender_gltf_fk.py fk GLTF PREFIX.bodyN.bl OUT FPS
        FK of skin "BodyN" from the file's nodes (TRS, LINEAR samplers; rotations
        interpolated component-wise and normalized, as Blender's
        quaternion curves are) at the frames and bones of the Blender
        dump, into OUT in the same format.
    python3 blender_gltf_fk.py shapes GLTF PREFIX.shapes FPS TOL
        Blender's shape keys are the file's targetNames, and their values
        at each dumped frame match the file's weights within TOL.

    python3 blender_gltf_fk.py weightkeys REDUCED.glb ALL.glb
        The face's weights channel of REDUCED has fewer keys than ALL's.

    python3 blender_gltf_fk.py sizes REDUCED.glb ALL.glb MIN_ANIM MIN_FILE
        The animation data of REDUCED against ALL's (--keys all) stored
        as one float accessor a channel (the writer before issue 17), and
        the whole files, as ratios of at least MIN_ANIM and MIN_FILE.

    python3 blender_gltf_fk.py keys ALL.bodyN.bl REDUCED.bodyN.bl MM DEG
        Blender's FK of a file with reduced keys against the same take's
        file of every key (--keys all): every bone's head within MM
        millimetres and its world rotation within DEG degrees at every
        dumped frame.

The joints are compared with the input capture by blender_fk.py check.
"""
import json
import math
import struct
import sys


# ---- the dump format (as tests/blender_fk.py) ----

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
            if v:
                c = [float(x) for x in v[1:]]
                rows[int(v[0])] = [tuple(c[3 * i:3 * i + 3]) for i in range(len(names))]
    assert int(head[3]) == len(names)
    return names, rows


# ---- inside Blender ----

def blender_dump(list_path):
    import numpy
    numpy.bool = bool
    import bpy

    jobs = [l.split() for l in open(list_path) if l.strip()]
    for path, prefix, fps in jobs:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        scene.render.fps = int(fps)
        scene.render.fps_base = 1.0
        bpy.ops.import_scene.gltf(filepath=path)
        shapes = None
        for ob in bpy.data.objects:
            if ob.type == "MESH" and ob.data.shape_keys and len(ob.data.shape_keys.key_blocks) > 1:
                shapes = ob.data.shape_keys
        arms = sorted([ob for ob in bpy.data.objects if ob.type == "ARMATURE"],
                      key=lambda o: o.name)
        ranges = []
        for ob in arms:
            act = ob.animation_data.action if ob.animation_data else None
            ranges.append(tuple(act.frame_range) if act else (0.0, 0.0))
        if shapes is not None and shapes.animation_data and shapes.animation_data.action:
            ranges.append(tuple(shapes.animation_data.action.frame_range))
        lo = max(0, min(math.ceil(r[0] - 1e-3) for r in ranges)) if ranges else 0
        hi = max(math.floor(r[1] + 1e-3) for r in ranges) if ranges else 0
        rows = {ob.name: [] for ob in arms}
        qrows = {ob.name: [] for ob in arms}
        shape_rows = []
        for k in range(lo, hi + 1):
            scene.frame_set(k)
            for ob in arms:
                mw = ob.matrix_world
                pts = []
                for pb in ob.pose.bones:
                    p = mw @ pb.head
                    pts.append((p.x, p.z, -p.y))  # Blender Z-up back to glTF's Y-up
                rows[ob.name].append((k, pts))
                qs = []
                for pb in ob.pose.bones:
                    q = (mw @ pb.matrix).to_quaternion()
                    qs.append((q.x, q.y, q.z, q.w))  # Blender's frame: angles compare alike
                qrows[ob.name].append((k, qs))
            if shapes is not None:
                shape_rows.append((k, [kb.value for kb in shapes.key_blocks[1:]]))
        for ob in arms:
            write_dump("%s.%s.bl" % (prefix, ob.name.lower()), [pb.name for pb in ob.pose.bones],
                       rows[ob.name])
            with open("%s.%s.blq" % (prefix, ob.name.lower()), "w") as f:
                for k, qs in qrows[ob.name]:
                    f.write(str(k) + " " + " ".join("%.9f %.9f %.9f %.9f" % q for q in qs) + "\n")
        if shapes is not None:
            with open(prefix + ".shapes", "w") as f:
                f.write(" ".join(kb.name for kb in shapes.key_blocks[1:]) + "\n")
                for k, vals in shape_rows:
                    f.write("%d %s\n" % (k, " ".join("%.7f" % v for v in vals)))
        print("dumped %s: %d armatures, frames %d..%d, shape keys %s" %
              (path, len(arms), lo, hi, "yes" if shapes is not None else "no"))


# ---- reading glTF with plain python ----

def read_gltf(path):
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        jlen = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + jlen])
        blen = struct.unpack_from("<I", data, 20 + jlen)[0]
        binary = data[28 + jlen:28 + jlen + blen]
    else:
        import base64
        doc = json.loads(data)
        uri = doc["buffers"][0]["uri"]
        binary = base64.b64decode(uri.split(",", 1)[1])
    return doc, binary


def accessor(doc, binary, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc["type"]]
    fmt = {5126: "f", 5122: "h", 5123: "H", 5125: "I", 5121: "B"}[acc["componentType"]]
    off = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    vals = struct.unpack_from("<%d%s" % (acc["count"] * comps, fmt), binary, off)
    if acc.get("normalized"):  # glTF's rule: max(c / (2^(bits-1) - 1), -1), unsigned c / max
        scale = {5121: 255.0, 5122: 32767.0, 5123: 65535.0}[acc["componentType"]]
        vals = [max(v / scale, -1.0) for v in vals]
    return [vals[i * comps:(i + 1) * comps] for i in range(acc["count"])]


def sample(times, values, t, rotation):
    """LINEAR sampling at t, held outside the keys."""
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    lo, hi = 0, len(times) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid
        else:
            hi = mid
    u = (t - times[lo]) / (times[hi] - times[lo])
    a, b = values[lo], values[hi]
    if rotation and sum(x * y for x, y in zip(a, b)) < 0:
        b = tuple(-x for x in b)
    v = tuple(x + u * (y - x) for x, y in zip(a, b))
    if rotation:
        n = math.sqrt(sum(x * x for x in v))
        v = tuple(x / n for x in v)
    return v


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def qrot(q, v):
    x, y, z, w = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def gltf_fk(args):
    path, bl_path, out, fps = args[0], args[1], args[2], float(args[3])
    doc, binary = read_gltf(path)
    names, bl = read_dump(bl_path)
    nodes = doc["nodes"]
    parent = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []):
            parent[c] = i
    chans = {}
    anim = doc.get("animations", [{}])[0]
    for ch in anim.get("channels", []):
        s = anim["samplers"][ch["sampler"]]
        times = [v[0] for v in accessor(doc, binary, s["input"])]
        chans[(ch["target"]["node"], ch["target"]["path"])] = (
            times, accessor(doc, binary, s["output"]))
    # The body's skin, named as its armature; its joints in dump order.
    body = "Body" + bl_path.rsplit(".body", 1)[1].split(".")[0]
    skin = ([sk for sk in doc["skins"] if sk.get("name") == body] + [None])[0]
    if skin is None or [nodes[j]["name"] for j in skin["joints"]] != names:
        print("FAIL: no skin %s with the bones of %s" % (body, bl_path))
        return 1
    rows = []
    for k in sorted(bl):
        t = k / fps
        memo = {}

        def world(i):
            if i in memo:
                return memo[i]
            n = nodes[i]
            tr = tuple(n.get("translation", (0.0, 0.0, 0.0)))
            ro = tuple(n.get("rotation", (0.0, 0.0, 0.0, 1.0)))
            if (i, "translation") in chans:
                tr = sample(*chans[(i, "translation")], t, False)
            if (i, "rotation") in chans:
                ro = sample(*chans[(i, "rotation")], t, True)
            if i in parent:
                pp, pr = world(parent[i])
                res = (tuple(a + b for a, b in zip(pp, qrot(pr, tr))), qmul(pr, ro))
            else:
                res = (tr, ro)
            memo[i] = res
            return res

        rows.append((k, [world(j)[0] for j in skin["joints"]]))
    write_dump(out, names, rows)
    return 0


def shapes(args):
    path, shapes_path, fps, tol = args[0], args[1], float(args[2]), float(args[3])
    doc, binary = read_gltf(path)
    lines = [l.split() for l in open(shapes_path) if l.strip()]
    bl_names, rows = lines[0], lines[1:]
    face = [i for i, n in enumerate(doc["nodes"]) if n.get("name") == "Face"][0]
    mesh = doc["meshes"][doc["nodes"][face]["mesh"]]
    names = mesh["extras"]["targetNames"]
    if bl_names != names:
        print("FAIL: Blender's shape keys %s... are not the targetNames %s..." %
              (bl_names[:3], names[:3]))
        return 1
    anim = doc["animations"][0]
    ch = [c for c in anim["channels"] if c["target"]["node"] == face and
          c["target"]["path"] == "weights"][0]
    s = anim["samplers"][ch["sampler"]]
    times = [v[0] for v in accessor(doc, binary, s["input"])]
    flat = [v[0] for v in accessor(doc, binary, s["output"])]
    n = len(names)
    keys = [tuple(flat[i * n:(i + 1) * n]) for i in range(len(times))]
    worst, moving = 0.0, 0.0
    for r in rows:
        k, vals = int(r[0]), [float(x) for x in r[1:]]
        ours = sample(times, keys, k / fps, False)
        worst = max(worst, max(abs(a - b) for a, b in zip(vals, ours)))
        moving = max(moving, max(vals))
    ok = worst <= tol and moving > 0.1
    print("%s %-28s %d shape keys = targetNames, %d frames: largest difference %.2g, "
          "largest weight %.2f" % ("ok  " if ok else "FAIL", path.split("/")[-1], n, len(rows),
                                   worst, moving))
    return 0 if ok else 1


def weightkeys(args):
    """The face's weights channel of REDUCED has fewer keys than ALL's."""
    counts = []
    for path in args[:2]:
        doc, binary = read_gltf(path)
        face = [i for i, n in enumerate(doc["nodes"]) if n.get("name") == "Face"][0]
        anim = doc["animations"][0]
        ch = [c for c in anim["channels"] if c["target"]["node"] == face and
              c["target"]["path"] == "weights"][0]
        counts.append(doc["accessors"][anim["samplers"][ch["sampler"]]["input"]]["count"])
    ok = counts[0] < counts[1]
    print("%s %-28s weights keys %d of %d" % ("ok  " if ok else "FAIL", args[0].split("/")[-1],
                                             counts[0], counts[1]))
    return 0 if ok else 1


def keys(args):
    """Blender's FK of a reduced file against the file of every key."""
    all_bl, red_bl, mm, deg = args[0], args[1], float(args[2]), float(args[3])
    na, ra = read_dump(all_bl)
    nr, rr = read_dump(red_bl)
    if na != nr or sorted(ra) != sorted(rr):
        print("FAIL: %s and %s pose different bones or frames" % (all_bl, red_bl))
        return 1

    def quats(path):
        rows = {}
        for line in open(path):
            v = line.split()
            if v:
                c = [float(x) for x in v[1:]]
                rows[int(v[0])] = [tuple(c[4 * i:4 * i + 4]) for i in range(len(c) // 4)]
        return rows
    qa, qr = quats(all_bl + "q"), quats(red_bl + "q")
    worst_p = worst_q = 0.0
    where = None
    for k in ra:
        for j, (a, b) in enumerate(zip(ra[k], rr[k])):
            d = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b))) * 1e3
            if d > worst_p:
                worst_p, where = d, (k, na[j])
        for a, b in zip(qa[k], qr[k]):
            dot = abs(sum(x * y for x, y in zip(a, b))) / math.sqrt(
                sum(x * x for x in a) * sum(y * y for y in b))
            worst_q = max(worst_q, math.degrees(2 * math.acos(min(1.0, dot))))
    ok = worst_p <= mm and worst_q <= deg and len(ra) > 10
    print("%s %-28s Blender's FK vs --keys all, %d frames x %d bones: %.3f mm (frame %s, %s), "
          "%.3f degrees; bound %g mm, %g degrees" %
          ("ok  " if ok else "FAIL", red_bl.split("/")[-1], len(ra), len(na), worst_p,
           where[0] if where else "-", where[1] if where else "-", worst_q, mm, deg))
    return 0 if ok else 1


def anim_bytes(path):
    """The animation data of a glTF: the bytes of the accessors its
    samplers use, each counted once; and the same with every sampler's
    output counted for itself, in floats (one accessor a channel, as
    Reflecta's writer stored every key before issue 17)."""
    doc, _ = read_gltf(path)
    size = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def nbytes(i, float_only=False):
        a = doc["accessors"][i]
        return a["count"] * comps[a["type"]] * (4 if float_only else size[a["componentType"]])
    samplers = [s for a in doc.get("animations", []) for s in a["samplers"]]
    used = {s["input"] for s in samplers} | {s["output"] for s in samplers}
    floats = sum(nbytes(i) for i in {s["input"] for s in samplers}) + \
        sum(nbytes(s["output"], True) for s in samplers)
    return sum(nbytes(i) for i in used), floats


def sizes(args):
    """Issue 17's figures: REDUCED.glb against ALL.glb (--keys all) as
    ratios: the animation data against ALL's stored as every key in
    floats, and the whole file; each at least its minimum."""
    red, full, min_anim, min_file = args[0], args[1], float(args[2]), float(args[3])
    import os
    red_anim, _ = anim_bytes(red)
    _, full_anim = anim_bytes(full)
    ra, rf = full_anim / red_anim, os.path.getsize(full) / os.path.getsize(red)
    ok = ra >= min_anim and rf >= min_file
    print("%s %-28s animation data %d bytes against every key %d: %.1fx (at least %g); "
          "file %d against %d bytes: %.1fx (at least %g)" %
          ("ok  " if ok else "FAIL", red.split("/")[-1], red_anim, full_anim, ra, min_anim,
           os.path.getsize(red), os.path.getsize(full), rf, min_file))
    return 0 if ok else 1


def main(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    cmd, args = argv[0], argv[1:]
    if cmd == "dump":
        blender_dump(args[0])
        return 0
    return {"fk": gltf_fk, "shapes": shapes, "keys": keys, "weightkeys": weightkeys,
            "sizes": sizes}[cmd](args)


if __name__ == "__main__":
    rc = main(sys.argv)
    if "bpy" not in sys.modules:
        sys.exit(rc)
