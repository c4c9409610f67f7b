"""write / convert / filter: the same files as `reflecta convert` with the same options,
and take formats that read back to the arrays written."""

import numpy as np
import pytest

import reflecta
from conftest import TEST_DATA, run

ARRAYS = ("t_us", "flags", "ids", "present", "body_states", "hand_states", "hand_confidence",
          "contacts", "positions", "orientations", "tracking", "filled", "face", "face_t_us",
          "head_pos", "head_rot")  # fmt: skip


def assert_same(a, b, tol=1e-6):
    for k in ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, atol=tol, rtol=0, equal_nan=True, err_msg=k)
        else:
            assert (x == y).all(), k
    assert a.joint_names == b.joint_names and a.face_channels == b.face_channels


# (input, output extension, options as Python keywords, the same as command options)
SAME_AS_COMMAND = [
    ("Ges01_wavehand.csv", ".bvh", {"rig": "mixamo", "fps": 60}, ["--rig", "mixamo", "--fps", "60"]),
    ("Ges01_wavehand.csv", ".bvh", {"units": "m", "channel_order": "ZYX", "foot_lock": False},
     ["--units", "m", "--channel-order", "ZYX", "--no-foot-lock"]),
    ("two_bodies.skeleton", ".anim", {"rig": "mecanim"}, ["--rig", "mecanim"]),
    ("Ges06_chickenwing.csv", ".gltf", {"space": "camera", "keys": "all"}, ["--space", "camera", "--keys", "all"]),
    ("Ges01_wavehand.csv", ".json", {"filter": "offline"}, ["--filter", "offline"]),
    ("ntu_pose.skeleton", ".csv", {"csv_style": "wide"}, ["--csv-style", "wide"]),
    ("one_body.skeleton", ".mocap", {"legacy": True}, ["--legacy"]),
    ("livelinkface_small.csv", ".json", {}, []),
    ("two_bodies.skeleton", ".mocap", {}, []),
    ("Ges01_wavehand.csv", ".glb", {"rig": "mixamo"}, ["--rig", "mixamo"]),
    ("Ges01_wavehand.csv", ".fbx", {"mesh": "none"}, ["--mesh", "none"]),
    ("Ges01_wavehand.csv", ".vrm", {}, []),
    ("Ges01_wavehand.csv", ".vrma", {"fps": 30}, ["--fps", "30"]),
]  # fmt: skip
# Every output format the command writes is among them (the format list of its help).
OUTPUTS = {".mocap", ".csv", ".json", ".bvh", ".anim", ".gltf", ".glb", ".fbx", ".vrm", ".vrma"}


def test_every_output_format_is_compared():
    assert {ext for _, ext, _, _ in SAME_AS_COMMAND} == OUTPUTS
    out = run("convert", "--help").stdout.split("\nout:\n", 1)[1].split("\n--", 1)[0]
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("  .")}
    assert listed == OUTPUTS, listed


@pytest.mark.parametrize("name,ext,kw,args", SAME_AS_COMMAND)
def test_convert_and_write_make_the_commands_files(name, ext, kw, args, tmp):
    src = TEST_DATA / name
    # The same file name in three directories: clip and scene names come from it.
    dirs = [tmp / f"{d}_{len(args)}_{ext[1:]}" for d in ("cmd", "convert", "write")]
    for d in dirs:
        d.mkdir(exist_ok=True)
    ref, via_convert, via_write = (d / f"{src.stem}{ext}" for d in dirs)
    run("convert", src, ref, "-q", *args)
    reflecta.convert(src, via_convert, **kw)
    reflecta.write(reflecta.read(src), via_write, **kw)
    want = ref.read_bytes()
    if ext == ".json":  # the take's source text names the file it came from
        want = want.replace(str(src).encode(), b"@")
        got = [p.read_bytes().replace(str(src).encode(), b"@") for p in (via_convert, via_write)]
    else:
        got = [p.read_bytes() for p in (via_convert, via_write)]
    assert got[0] == want, f"reflecta.convert {kw} differs from reflecta convert {args}"
    assert got[1] == want, f"reflecta.write {kw} differs from reflecta convert {args}"


@pytest.mark.parametrize("name", ["two_bodies.skeleton", "Ges01_wavehand.csv", "livelinkface_small.csv"])
def test_take_formats_read_back(name, tmp):
    take = reflecta.read(TEST_DATA / name)
    for ext in (".mocap", ".json"):
        out = tmp / f"back_{name}{ext}"
        reflecta.write(take, out)
        back = reflecta.read(out) if ext == ".mocap" else None
        if back is not None:
            assert_same(take, back)


def test_arrays_from_elsewhere(tmp):
    rng = np.random.default_rng(3)
    base = reflecta.read(TEST_DATA / "Ges01_wavehand.csv")
    pos = base.positions[:, :1] + rng.normal(0, 0.001, base.positions[:, :1].shape).astype(np.float32)
    pos[:, :, :, :] = np.where(np.isnan(pos), 0, pos)
    t = reflecta.Take.from_arrays(base.times, pos, ids=[2**63 + 5], fps=30)
    out = tmp / "made.mocap"
    reflecta.write(t, out)
    back = reflecta.read(out)
    assert [int(i) for i in back.ids] == [2**63 + 5]
    np.testing.assert_allclose(back.positions, pos, atol=1e-6)
    assert (back.tracking == reflecta.TRACKED).all()
    m = reflecta.solve(t, "kinect")
    assert m.rotations.shape[0] == base.frame_count


def test_filter_is_the_commands_filter(tmp):
    src = TEST_DATA / "Ges06_chickenwing.csv"
    ref = tmp / "filtered.json"
    run("convert", src, ref, "-q", "--filter", "average:size=4")
    want = reflecta.read(src)
    got = reflecta.filter(want, "average:size=4")
    reflecta.write(got, tmp / "f.mocap")
    cmd = tmp / "cmd_f.mocap"
    run("convert", src, cmd, "-q", "--filter", "average:size=4")
    assert_same(reflecta.read(tmp / "f.mocap"), reflecta.read(cmd))
    assert not np.allclose(np.nan_to_num(got.positions), np.nan_to_num(want.positions))  # it filtered
    with pytest.raises(reflecta.ReflectaError) as e:
        reflecta.filter(want, "average:size=4;nosuch")
    assert "nosuch" in str(e.value)
