"""reflecta.Client against a real `reflecta serve` on loopback (started and stopped here)."""

import socket
import subprocess
import time

import numpy as np
import pytest

import reflecta
from conftest import BIN


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(tmp, *args):
    port = free_port()
    log = open(tmp / f"serve.{port}.log", "w")
    p = subprocess.Popen(
        [BIN, "serve", *args, "--listen", f"tcp:127.0.0.1:{port}", "--wait-clients", "1",
         "--no-keys", "--window", "off", "--timeout", "120"],
        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    return p, f"tcp:127.0.0.1:{port}"


def connect(addr, proc):
    deadline = time.monotonic() + 20
    while True:
        try:
            return reflecta.Client(addr, timeout=5)
        except reflecta.ReflectaError:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise
            time.sleep(0.1)


def stop(proc):
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


def test_client_receives_300_of_300_frames(tmp):
    rec = tmp / "stream.mocap"
    proc, addr = serve(tmp, "synthetic:fps=30,face=1", "--duration", "10", "--filter", "none",
                       "--record", str(rec))  # fmt: skip
    try:
        with connect(addr, proc) as c:
            assert c.joint_names == list(reflecta.KINECT_JOINTS) and c.fps == 30
            frames = list(c.frames(timeout=10))
            stats = c.stats
            assert c.closed
    finally:
        stop(proc)
    assert len(frames) == 300, len(frames)
    assert [f.seq for f in frames] == list(range(frames[0].seq, frames[0].seq + 300))
    assert stats["frames"] == 300 and stats["gaps"] == 0 and stats["bad"] == 0
    assert all(f.recv_mono_ns >= f.send_mono_ns > 0 for f in frames)
    # What came over the wire is what the server recorded (no filter: the same frames).
    take = reflecta.read(rec)
    assert take.frame_count == 300
    got = np.stack([f.positions[0] for f in frames])
    assert [int(f.ids[0]) for f in frames] == [int(take.ids[0])] * 300
    assert [f.t_us for f in frames] == take.t_us.tolist()
    np.testing.assert_allclose(got, take.positions[:, 0], atol=1e-6, rtol=0)
    assert (np.stack([f.tracking[0] for f in frames]) == take.tracking[:, 0]).all()
    faces = [f.face for f in frames if f.face is not None]
    assert faces and len(faces[0]) == len(c.face_channels) == 17


def test_client_controls_recording(tmp):
    proc, addr = serve(tmp, "synthetic:fps=30", "--duration", "4", "--record-dir", str(tmp))
    try:
        with connect(addr, proc) as c:
            it = c.frames(timeout=10)
            for _ in range(15):
                next(it)
            c.start_recording("from_python.mocap")
            for _ in range(30):
                next(it)
            c.mark("wave")
            for _ in range(15):
                next(it)
            c.stop_recording()
            rest = list(it)
            with pytest.raises(reflecta.ReflectaError):
                c.control("rewind")
    finally:
        stop(proc)
    kinds = [(e.type, e.label) for e in c.events]
    assert ("started", "") in kinds and ("stopped", "") in kinds, kinds
    assert any(t == "mark" and label == "wave" for t, label in kinds), kinds
    started = next(e for e in c.events if e.type == "started")
    assert started.path.endswith("from_python.mocap")
    take = reflecta.read(tmp / "from_python.mocap")
    stopped = next(e for e in c.events if e.type == "stopped")
    assert take.frame_count == stopped.frames, (take.frame_count, stopped.frames)
    # 45 frames were read between start and stop, but a client that lags the
    # stream (a loaded machine) sends start late in stream time: the take holds
    # at least the 15 frames read after the mark, which is in it.
    assert 15 <= take.frame_count <= 75, take.frame_count
    assert len(rest) > 0


def test_no_server_raises():
    with pytest.raises(reflecta.ReflectaError) as e:
        reflecta.Client(f"tcp:127.0.0.1:{free_port()}", timeout=0.5)
    assert e.value.name == "RF_EIO", str(e.value)
