"""anim_keys_fk.py - the FK of a reduced Unity clip against the clip of every key.

    python3 anim_keys_fk.py ALL.anim RIG.bvh FPS [--gaps T:G,...] REDUCED.anim MM DEG [...]

(each REDUCED.anim MM DEG triple checked against ALL.anim, read once)

Our own reading of both clips, independent of Reflecta's C code: PyYAML
parses them (Unity's !u! tags read as plain mappings) and numpy evaluates
every curve as Unity does for keys with tangentMode 0 and weightedMode 0:
the cubic Hermite between two keys with the left key's outSlope and the
right key's inSlope,

    v(t) = h00(u) v0 + h10(u) dt out0 + h01(u) v1 + h11(u) dt in1,
    u = (t - t0) / dt, h00 = 2u^3 - 3u^2 + 1, h10 = u^3 - 2u^2 + u,
    h01 = -2u^3 + 3u^2, h11 = u^3 - u^2,

held at the end keys outside them, quaternions normalized. The rig (bone
names, parents and rest offsets, End Sites included) comes from RIG.bvh, a
BVH of the same take and rig written with --units m; its right-handed
offsets go to Unity's frame as (x, y, -z), as the clip's values do. Every
joint is posed at every grid frame k / FPS (k up to m_StopTime * FPS) from
the m_RotationCurves and the root's m_PositionCurves of each clip, and:

  - every joint's world position of REDUCED is within MM millimetres and its
    world rotation within DEG degrees of ALL's, at every frame;
  - the same for the pose from REDUCED's m_EditorCurves (m_LocalRotation.x/y/z/w
    and m_LocalPosition.x/y/z, each component its own curve), against ALL's
    vector curves (ALL is read without its editor curves: with every key
    they are the vector curves' own keys, and two thirds of its bytes);
  - each editor curve (one a component) has keys of its own, as Unity's
    own clips do, but only keys of its vector curve (same times, same
    values), and the union of a curve's components' key times is the
    vector curve's key times (Unity's rule: "transform curves always get
    combined and their keyframes is always the union of all keyframe
    points", AnimationUtility.GetEditorCurve);
  - REDUCED has fewer keys than ALL; with --gaps (T:G seconds from the
    start, the gaps `reflecta info` lists), every curve that changes keeps
    the grid frames just before T and just after T + G.
Prints the figures; exit 1 on any failure.
"""
import math
import sys

import numpy as np
import yaml


class UnityLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    pass


UnityLoader.add_multi_constructor("tag:unity3d.com,2011:",
                                  lambda loader, suffix, node: loader.construct_mapping(node, deep=True))

AXES = "xyzw"


def load_clip(path, editor=True):
    """The clip's AnimationClip mapping; editor False reads it without its
    m_EditorCurves (two thirds of a --keys all clip's bytes, and of the
    time PyYAML takes)."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if not editor:
        a, b = text.find("\n  m_EditorCurves:\n"), text.find("\n  m_EulerEditorCurves:")
        if 0 <= a < b:
            text = text[:a] + "\n  m_EditorCurves: []" + text[b:]
    docs = list(yaml.load_all(text, Loader=UnityLoader))
    return docs[0]["AnimationClip"]


def vec_keys(entry, comps):
    """A curve's keys as numpy arrays: times (n), values, in and out slopes (n x comps)."""
    ks = entry["curve"]["m_Curve"]
    t = np.array([float(k["time"]) for k in ks])

    def comp(k, field):
        v = k[field]
        return [float(v[a]) for a in AXES[:comps]] if isinstance(v, dict) else [float(v)]
    return (t, np.array([comp(k, "value") for k in ks]), np.array([comp(k, "inSlope") for k in ks]),
            np.array([comp(k, "outSlope") for k in ks]))


def hermite(keys, times):
    """Unity's evaluation of a curve at times (numpy), one row a time."""
    t, v, ins, outs = keys
    if len(t) == 1:
        return np.repeat(v[:1], len(times), axis=0)
    tt = np.clip(times, t[0], t[-1])
    i = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
    dt = (t[i + 1] - t[i])[:, None]
    u = ((tt - t[i])[:, None]) / dt
    u2, u3 = u * u, u * u * u
    return ((2 * u3 - 3 * u2 + 1) * v[i] + (u3 - 2 * u2 + u) * dt * outs[i] +
            (-2 * u3 + 3 * u2) * v[i + 1] + (u3 - u2) * dt * ins[i + 1])


def evaluate(keys, times):
    """A vector curve's keys, or editor curves ({axis: keys}) each evaluated alone."""
    if isinstance(keys, dict):
        return np.hstack([hermite(keys[a], times) for a in AXES[:len(keys)]])
    return hermite(keys, times)


def read_rig(path):
    """BVH hierarchy: names, parents, offsets (metres, right-handed)."""
    names, parents, offsets, stack = [], [], [], []
    tokens = open(path).read().split("MOTION")[0].split()
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        if tok in ("ROOT", "JOINT"):
            names.append(tokens[i + 1])
            parents.append(stack[-1] if stack else -1)
            i += 2
        elif tok == "End":
            names.append(names[stack[-1]] + "_End")
            parents.append(stack[-1])
            i += 2
        elif tok == "{":
            stack.append(len(names) - 1)
            i += 1
        elif tok == "}":
            stack.pop()
            i += 1
        elif tok == "OFFSET":
            offsets.append([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        else:
            i += 1
    return names, parents, np.array(offsets)


def qmul(a, b):
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz],
                    axis=-1)


def qrot(q, v):
    u, w = q[..., :3], q[..., 3:4]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def normalize(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def curves_of(clip, editor):
    """{bone: rotation keys}, root position keys (or None), and the key lists."""
    rots, pos = {}, None
    if not editor:
        for e in clip["m_RotationCurves"] or []:
            rots[(e["path"] or "").split("/")[-1]] = vec_keys(e, 4)
        for e in clip["m_PositionCurves"] or []:
            pos = vec_keys(e, 3)
        return rots, pos
    comps = {}
    for e in clip["m_EditorCurves"] or []:
        attr = e["attribute"]
        if attr.startswith("m_LocalRotation.") or attr.startswith("m_LocalPosition."):
            comps.setdefault(((e["path"] or "").split("/")[-1], attr[:-2]), {})[attr[-1]] = \
                vec_keys(e, 1)
    for (bone, kind), c in comps.items():
        n = 4 if kind == "m_LocalRotation" else 3
        axes = AXES[:n]
        if sorted(c) != sorted(axes):
            raise SystemExit("FAIL: %s %s: editor components %s" % (bone, kind, sorted(c)))
        merged = {a: c[a] for a in axes}
        if kind == "m_LocalRotation":
            rots[bone] = merged
        else:
            pos = merged
    return rots, pos


def pose(rig, rots, pos, times):
    """World positions and rotations (frames x joints x 3 / 4), Unity frame."""
    names, parents, offsets = rig
    n = len(times)
    wp = np.zeros((n, len(names), 3))
    wq = np.zeros((n, len(names), 4))
    for j, name in enumerate(names):
        q = normalize(evaluate(rots[name], times)) if name in rots else \
            np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        off = offsets[j] * [1, 1, -1]
        t = evaluate(pos, times) if parents[j] < 0 and pos is not None else np.tile(off, (n, 1))
        if parents[j] < 0:
            wp[:, j], wq[:, j] = t, q
        else:
            p = parents[j]
            wq[:, j] = qmul(wq[:, p], q)
            wp[:, j] = wp[:, p] + qrot(wq[:, p], t)
    return wp, wq


def main(argv):
    all_path, bvh, fps = argv[1], argv[2], float(argv[3])
    rest = argv[4:]
    gaps = []
    if len(rest) >= 2 and rest[0] == "--gaps":
        gaps = [tuple(float(x) for x in g.split(":")) for g in rest[1].split(",") if g]
        rest = rest[2:]
    rig = read_rig(bvh)
    ca = load_clip(all_path, editor=False)
    rc = 0
    for i in range(0, len(rest) - 2, 3):
        rc |= check_one(ca, rig, bvh, fps, gaps, rest[i], float(rest[i + 1]), float(rest[i + 2]))
    return rc


def check_one(ca, rig, bvh, fps, gaps, red_path, mm, deg):
    fails = []
    cr = load_clip(red_path)
    frames = int(round(float(ca["m_AnimationClipSettings"]["m_StopTime"]) * fps)) + 1
    times = np.arange(frames) / fps
    worst = {}
    for editor in (False, True):
        ra, pa = curves_of(ca, False)  # ALL's editor curves are its vector curves' keys
        rr, pr = curves_of(cr, editor)
        if sorted(ra) != sorted(rr) or (pa is None) != (pr is None):
            fails.append("the clips animate different bones")
            continue
        missing = [b for b in ra if b not in rig[0]]
        if missing:
            fails.append("bones %s are not in %s" % (missing[:3], bvh))
            continue
        wpa, wqa = pose(rig, ra, pa, times)
        wpr, wqr = pose(rig, rr, pr, times)
        dp = np.linalg.norm(wpa - wpr, axis=-1) * 1e3
        dq = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(wqa * wqr, axis=-1)), 0, 1)))
        worst[editor] = (dp.max(), dq.max(), np.unravel_index(dp.argmax(), dp.shape))
        if dp.max() > mm or dq.max() > deg:
            f, j = np.unravel_index(dp.argmax() if dp.max() > mm else dq.argmax(), dp.shape)
            fails.append("%s curves: %.3f mm, %.3f degrees at worst (frame %d, %s); bound %g mm, "
                         "%g degrees" % ("editor" if editor else "vector", dp.max(), dq.max(), f,
                                         rig[0][j], mm, deg))
    # The editor curves carry the vector curves' keys.
    rv, pv = curves_of(cr, False)
    re_, pe = curves_of(cr, True)
    editor_keys = 0
    for bone, k in list(rv.items()) + ([("<root position>", pv)] if pv is not None else []):
        e = pe if bone == "<root position>" else re_.get(bone)
        if e is None:
            fails.append("%s: no editor curves" % bone)
            break
        union, bad = set(), None
        at = {t: i for i, t in enumerate(k[0])}
        for i, a in enumerate(AXES[:k[1].shape[1]]):
            t, v = e[a][0], e[a][1][:, 0]
            editor_keys += len(t)
            union.update(t)
            if any(x not in at for x in t):
                bad = "%s.%s has keys at times the vector curve has none" % (bone, a)
            elif np.any(v != np.array([k[1][at[x], i] for x in t])):
                bad = "%s.%s: key values differ from the vector curve's" % (bone, a)
        if bad is None and sorted(union) != sorted(k[0]):
            bad = "%s: the editor keys' union is not the vector curve's keys" % bone
        if bad:
            fails.append(bad)
            break
    keys_all = sum(len(e["curve"]["m_Curve"]) for kind in ("m_RotationCurves", "m_PositionCurves")
                   for e in ca[kind] or [])
    keys_red = sum(len(e["curve"]["m_Curve"]) for kind in ("m_RotationCurves", "m_PositionCurves")
                   for e in cr[kind] or [])
    if not keys_red < keys_all:
        fails.append("%d keys reduced, %d in all" % (keys_red, keys_all))
    # Gap edges stay keyed on every curve that changes.
    unkeyed = 0
    for gt, gl in gaps:
        edges = (int(math.floor(gt * fps + 1e-6)), int(math.ceil((gt + gl) * fps - 1e-6)))
        for bone, k in list(rv.items()) + [("root", pv)]:
            if k is None or np.all(k[1] == k[1][0]) and len(k[0]) <= 2:
                continue
            kf = set(int(round(t * fps)) for t in k[0])
            unkeyed += sum(e not in kf for e in edges if e < frames)
    if unkeyed:
        fails.append("%d gap edges without a key" % unkeyed)
    w = worst.get(False, (0, 0, (0, 0)))
    we = worst.get(True, (0, 0, (0, 0)))
    print("%s %s: %d frames, %d joints; keys %d of %d (%.1f%%), editor %d; FK vs all: %.3f mm, %.3f degrees "
          "(editor curves %.3f mm, %.3f degrees); bound %g mm, %g degrees; %d gaps keyed" %
          ("ok  " if not fails else "FAIL", red_path.split("/")[-1], frames, len(rig[0]), keys_red,
           keys_all, 100.0 * keys_red / max(keys_all, 1), editor_keys, w[0], w[1], we[0], we[1], mm, deg,
           len(gaps)))
    for f in fails:
        print("FAIL %s: %s" % (red_path.split("/")[-1], f))
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
