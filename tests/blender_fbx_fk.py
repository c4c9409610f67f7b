"""blender_fbx_fk.py - checks Reflecta's FBX export with Blender as the peer.

Two roles in one file (no numpy: Debian's Blender 3.4 Python has none).

Inside Blender, import each FBX and dump what the importer made of it:

    blender -b --factory-startup --python blender_fbx_fk.py -- dump LIST

  LIST has one job a line: "FBX PREFIX". The file is imported with
  bpy.ops.import_scene.fbx and its default options (the file's own axes,
  units and frame rate). Per armature A, PREFIX.A.bl gets the world head
  of every pose bone at every frame of its action (metres, converted back
  from Blender's Z-up to the file's Y-up; the dump format of
  blender_fk.py). PREFIX.info gets "fps F", one "armature NAME BONES
  FRAMES" line each and one "mesh NAME VERTICES SHAPEKEYS" line each;
  PREFIX.shapes the shape-key values of every mesh with shape keys, per
  frame ("names" line, then "FRAME v1 v2 ...").

With plain python3, compare:

    python3 blender_fbx_fk.py fk FBX_DUMP BVH_DUMP TOL
        Every bone of BVH_DUMP (our FK of the BVH of the same take,
        test_skeleton --bvh-fk) is in FBX_DUMP with the same frames, and
        every head is within TOL metres of it.
    python3 blender_fbx_fk.py shapes SHAPES TAKE.json FPS TOL [SCALE]
        The shape keys are the take's face channels in order, and their
        values at every frame k are SCALE (default 1; 0.01 for Mixamo's
        0..100) times the take's face weights linearly interpolated at
        t0 + k / FPS (t0 the first body frame, else the first face frame),
        within TOL.
    python3 blender_fbx_fk.py info INFO FPS ARMATURES MESHES
        Blender's scene rate is FPS, and the file gave that many
        armatures and meshes.
"""
import json
import math
import sys

sys.path.insert(0, __file__.rsplit("/", 1)[0] if "/" in __file__ else ".")
from blender_fk import read_dump, write_dump, dist  # noqa: E402


# ---- inside Blender ----


def blender_dump(list_path):
    import bpy

    jobs = [l.split() for l in open(list_path) if l.strip()]
    scene = bpy.context.scene
    for fbx, prefix in jobs:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        bpy.ops.import_scene.fbx(filepath=fbx)
        info = ["fps %.6f" % (scene.render.fps / scene.render.fps_base)]
        shapes_rows, shape_names = None, []
        for ob in sorted(scene.objects, key=lambda o: o.name):
            if ob.type == "ARMATURE":
                act = ob.animation_data.action if ob.animation_data else None
                lo, hi = (int(round(x)) for x in act.frame_range) if act else (1, 1)
                names = [pb.name for pb in ob.pose.bones]
                rows = []
                for frame in range(lo, hi + 1):
                    scene.frame_set(frame)
                    pts = []
                    for pb in ob.pose.bones:
                        p = ob.matrix_world @ pb.head
                        pts.append((p.x, p.z, -p.y))
                    rows.append((frame - 1, pts))
                write_dump("%s.%s.bl" % (prefix, ob.name), names, rows)
                info.append("armature %s %d %d" % (ob.name, len(names), len(rows)))
            elif ob.type == "MESH":
                keys = ob.data.shape_keys
                blocks = list(keys.key_blocks)[1:] if keys else []
                info.append("mesh %s %d %d" % (ob.name, len(ob.data.vertices), len(blocks)))
                if blocks and shapes_rows is None:
                    act = keys.animation_data.action if keys.animation_data else None
                    lo, hi = (int(round(x)) for x in act.frame_range) if act else (1, 1)
                    shape_names = [b.name for b in blocks]
                    shapes_rows = []
                    for frame in range(lo, hi + 1):
                        scene.frame_set(frame)
                        shapes_rows.append((frame - 1, [b.value for b in blocks]))
        with open(prefix + ".info", "w") as f:
            f.write("\n".join(info) + "\n")
        if shapes_rows is not None:
            with open(prefix + ".shapes", "w") as f:
                f.write("names " + " ".join(shape_names) + "\n")
                for k, vals in shapes_rows:
                    f.write("%d %s\n" % (k, " ".join("%.7f" % v for v in vals)))
        print("dumped %s: %s" % (fbx, "; ".join(info)))


# ---- checks ----


def check_fk(args):
    fbx_path, bvh_path, tol = args[0], args[1], float(args[2])
    fnames, fb = read_dump(fbx_path)
    bnames, bv = read_dump(bvh_path)
    missing = [n for n in bnames if n not in fnames]
    if missing:
        print("FAIL %s: bones missing from the FBX armature: %s" % (fbx_path, " ".join(missing)))
        return 1
    if sorted(fb) != sorted(bv):
        print("FAIL %s: %d frames in Blender, %d in the BVH" % (fbx_path, len(fb), len(bv)))
        return 1
    worst, where = 0.0, ""
    for k in bv:
        for i, n in enumerate(bnames):
            d = dist(bv[k][i], fb[k][fnames.index(n)])
            if d > worst:
                worst, where = d, "%s at frame %d" % (n, k)
    ok = worst <= tol
    print("%s %-40s %3d bones x %4d frames: largest FBX-vs-BVH distance %.4f mm (%s)" %
          ("ok  " if ok else "FAIL", fbx_path.split("/")[-1], len(bnames), len(bv),
           worst * 1000, where or "-"))
    return 0 if ok else 1


def take_face(path):
    """(t0_us, names, [(t_us, weights)]) of a take JSON."""
    d = json.load(open(path))
    names = d["meta"].get("face_channels", [])
    body_t = [f["t_us"] for f in d["frames"] if f.get("body")]
    faces = [(f["face"]["t_us"], [f["face"]["weights"][n] for n in names])
             for f in d["frames"] if "face" in f]
    t0 = body_t[0] if body_t else faces[0][0]
    return t0, names, faces


def face_at(faces, t):
    if t <= faces[0][0]:
        return faces[0][1]
    if t >= faces[-1][0]:
        return faces[-1][1]
    lo, hi = 0, len(faces) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if faces[mid][0] <= t:
            lo = mid
        else:
            hi = mid
    (ta, wa), (tb, wb) = faces[lo], faces[hi]
    u = (t - ta) / (tb - ta) if tb > ta else 0.0
    return [a + u * (b - a) for a, b in zip(wa, wb)]


def check_shapes(args):
    shapes, take, fps, tol = args[0], args[1], float(args[2]), float(args[3])
    scale = float(args[4]) if len(args) > 4 else 1.0
    with open(shapes) as f:
        names = f.readline().split()[1:]
        rows = {}
        for line in f:
            v = line.split()
            rows[int(v[0])] = [float(x) for x in v[1:]]
    t0, tnames, faces = take_face(take)
    if names != tnames:
        print("FAIL %s: shape keys %s... are not the take's channels %s..." %
              (shapes, names[:3], tnames[:3]))
        return 1
    worst, moving = 0.0, 0
    for k, vals in rows.items():
        ref = face_at(faces, t0 + round(k * 1e6 / fps))
        for i, v in enumerate(vals):
            worst = max(worst, abs(v - scale * ref[i]))
            moving += abs(v) > 1e-3
    ok = worst <= tol and moving > 0
    print("%s %-40s %2d shape keys x %4d frames (%d non-zero values): largest difference %.2g" %
          ("ok  " if ok else "FAIL", shapes.split("/")[-1], len(names), len(rows), moving, worst))
    return 0 if ok else 1


def check_info(args):
    path, fps, arms, meshes = args[0], float(args[1]), int(args[2]), int(args[3])
    lines = [l.split() for l in open(path) if l.strip()]
    got_fps = float(lines[0][1])
    n_arm = sum(1 for l in lines if l[0] == "armature")
    n_mesh = sum(1 for l in lines if l[0] == "mesh")
    ok = abs(got_fps - fps) < 1e-3 and n_arm == arms and n_mesh == meshes
    print("%s %-40s scene %.3f fps, %d armatures, %d meshes (expected %g, %d, %d)" %
          ("ok  " if ok else "FAIL", path.split("/")[-1], got_fps, n_arm, n_mesh, fps, arms,
           meshes))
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
    return {"fk": check_fk, "shapes": check_shapes, "info": check_info}[cmd](args)


if __name__ == "__main__":
    rc = main(sys.argv)
    if "bpy" not in sys.modules:
        sys.exit(rc)
