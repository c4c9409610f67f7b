"""The rig solve as arrays: local rotations and the root per frame."""

from __future__ import annotations

import ctypes
from typing import List, Optional

import numpy as np

from . import _lib
from .errors import check
from .take import Take, _call_options, _Handle


class Motion:
    """One body of a take solved onto a rig (``reflecta.solve``).

    Shapes: N samples, K bones (End Sites included, parents before children).

    - ``t_us`` int64 (N,) and ``times`` float64 (N,): sample times (the body's own samples,
      so dropped frames show as gaps; or the grid points when solved with ``fps``);
    - ``root`` float32 (N, 3): the root bone's translation, metres;
    - ``rotations`` float32 (N, K, 4): local rotations (relative to the parent) as
      quaternions x, y, z, w; identity for End Sites;
    - ``filled`` bool (N, K): held or interpolated over lost joints (or a dropped frame);
    - ``contacts`` uint8 (N,): foot contacts (``CONTACT_LEFT | CONTACT_RIGHT``);
    - ``bone_names`` (K names), ``parents`` int16 (K,) (-1 for the root), ``offsets``
      float32 (K, 3) (rest offsets from the parent, metres, refitted to the performer),
      ``end_sites`` bool (K,);
    - ``rig`` ("kinect", "mecanim", "mixamo" or "custom"), ``body_id`` (the tracking id),
      ``scale`` (performer / default performer), ``standard`` (True in the standard space:
      the floor at y = 0, facing +Z), ``fps`` (the grid's rate, 0 for own samples).

    FK (``world_positions``): ``world_rot[i] = world_rot[parent] * rotations[i]``,
    ``world[i] = world[parent] + world_rot[parent] * offsets[i]``, the root at
    ``root + offsets[0]``: the same as the BVH export's channels.
    """

    t_us: np.ndarray
    root: np.ndarray
    rotations: np.ndarray
    filled: np.ndarray
    contacts: np.ndarray
    parents: np.ndarray
    offsets: np.ndarray
    end_sites: np.ndarray

    def __init__(self) -> None:
        self.bone_names: List[str] = []
        self.rig = ""
        self.body_id = 0
        self.scale = 1.0
        self.standard = False
        self.fps = 0.0

    @property
    def times(self) -> np.ndarray:
        return self.t_us.astype(np.float64) * 1e-6

    def bone(self, name: str) -> int:
        """Index of a bone by name."""
        try:
            return self.bone_names.index(name)
        except ValueError:
            raise KeyError(f"no bone {name!r} in the {self.rig} rig") from None

    def world_positions(self) -> np.ndarray:
        """FK: world positions (N, K, 3) float64 of every bone's origin, metres."""
        n, k = self.rotations.shape[:2]
        q = self.rotations.astype(np.float64)
        wr = np.zeros((n, k, 4))
        wp = np.zeros((n, k, 3))
        off = self.offsets.astype(np.float64)
        for i in range(k):
            p = int(self.parents[i])
            if p < 0:
                wr[:, i] = q[:, i]
                wp[:, i] = self.root + off[i]
            else:
                wr[:, i] = quat_mul(wr[:, p], q[:, i])
                wp[:, i] = wp[:, p] + quat_rotate(wr[:, p], off[i])
        return wp

    def __repr__(self) -> str:
        return (
            f"<reflecta.Motion {self.rig} body {self.body_id}: {self.t_us.shape[0]} samples, "
            f"{len(self.bone_names)} bones>"
        )


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (..., 4) stored x, y, z, w."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates vectors v (..., 3) by unit quaternions q (..., 4) x, y, z, w."""
    q = np.asarray(q, dtype=np.float64)
    u = q[..., :3]
    w = q[..., 3:4]
    v = np.broadcast_to(np.asarray(v, dtype=np.float64), u.shape)
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def solve(
    take: Take,
    rig: Optional[str] = None,
    *,
    body: int = 0,
    fps: Optional[float] = None,
    space: str = "standard",
    foot_lock: bool = True,
    mirror: bool = False,
    calibration: Optional[str] = None,
    filter: Optional[str] = None,
) -> Motion:
    """Solves one body of ``take`` onto a rig, as the animation exports do.

    - ``rig``: "kinect" (the default for Kinect takes: the 25 JointType names, and
      ClavicleLeft/Right, ThumbBaseLeft/Right above the shoulders and the thumbs), "mecanim"
      (Unity HumanBodyBones) or "mixamo" ("mixamorig:Hips", ...); a custom take (read from
      BVH) keeps its own hierarchy (``None``);
    - ``body``: index into ``take.ids`` (bodies in order of first appearance);
    - ``fps``: ``None`` for the body's own samples (real times, gaps kept); ``0`` for the
      grid the BVH export uses by default (the take's nominal rate), or a rate: poses
      interpolated on that grid, dropped frames filled (and flagged);
    - ``space``: "standard" (origin on the floor under the performer's first position,
      +Y up, facing +Z) or "camera" (the sensor's space, turned to face +Z);
    - ``foot_lock``: hold the feet during floor contacts; ``mirror``: swap left and right;
    - ``calibration``: "reflecta-2015" or a calibration file (the original's path; needs
      orientations);
    - ``filter``: a filter chain applied first (``"offline"`` is what ``reflecta convert``
      applies to a BVH export by default); ``None`` solves the data as it is.

    ``solve(take, "kinect", fps=0, filter="offline")`` gives the poses of
    ``reflecta convert take.csv out.bvh`` (whose channels are these rotations as Euler
    angles, and the root in centimetres). Raises ``ReflectaError``.
    """
    lib = _lib.lib()
    opts = {
        "rig": rig,
        "fps": None if fps is None else float(fps),
        "space": space,
        "foot_lock": foot_lock,
        "mirror": mirror,
        "calibration": calibration,
        "filter": filter,
    }
    if not 0 <= body < take.body_count:
        raise IndexError(f"body {body} asked, the take has {take.body_count}")
    m = ctypes.c_void_p()
    with _Handle(take) as h:
        check(_call_options(lib.rf_arrays_solve, ctypes.byref(m), h, body, options=opts))
    try:
        info = _lib.MotionInfo()
        lib.rf_arrays_motion_info_get(m, ctypes.byref(info))
        n, k = info.samples, info.bones
        out = Motion()
        out.t_us = np.empty(n, dtype=np.int64)
        out.root = np.empty((n, 3), dtype=np.float32)
        out.rotations = np.empty((n, k, 4), dtype=np.float32)
        filled = np.empty((n, k), dtype=np.uint8)
        out.contacts = np.empty(n, dtype=np.uint8)
        out.parents = np.empty(k, dtype=np.int16)
        out.offsets = np.empty((k, 3), dtype=np.float32)
        end = np.empty(k, dtype=np.uint8)
        view = _lib.MotionView()
        view.t_us = out.t_us.ctypes.data
        view.root = out.root.ctypes.data
        view.local = out.rotations.ctypes.data
        view.filled = filled.ctypes.data
        view.contact = out.contacts.ctypes.data
        view.parents = out.parents.ctypes.data
        view.offsets = out.offsets.ctypes.data
        view.end_site = end.ctypes.data
        lib.rf_arrays_motion_fill(m, ctypes.byref(view))
        out.filled = filled.view(np.bool_)
        out.end_sites = end.view(np.bool_)
        out.bone_names = [lib.rf_arrays_motion_name(m, i).decode() for i in range(k)]
        out.rig = lib.rf_arrays_motion_name(m, ctypes.c_size_t(-1).value).decode()
        out.body_id = int(info.body_id)
        out.scale = float(info.scale)
        out.standard = bool(info.standard)
        out.fps = float(info.fps)
        return out
    finally:
        lib.rf_arrays_motion_free(m)
