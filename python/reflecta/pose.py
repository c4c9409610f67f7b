"""The live solve as arrays: one Kinect frame in, one rig pose out.

    from reflecta.pose import LiveSolver
    solver = LiveSolver("mecanim")
    for frame in client.frames():                     # or the rows of a take
        out = solver.update(frame_t_us, ids, positions, tracking)
        if out is not None:
            root, rotations = out                     # (3,), (K, 4) x y z w

The solve of ``reflecta serve --vmc-out`` (reflecta/solve_live.h through
reflecta/pose_arrays.h): the rest pose estimated from the samples so far
(often in the first seconds, then less often; held after 60 s), a 1/3 s
window solved on every frame, the feet held on the floor with
``foot_lock``. Poses are in the export frame (+Y up, metres, facing +Z), the
root where the sensor saw the performer (no standard space). Bone lengths
settle in the first seconds: ``rig()`` gives the current ones.
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_char_p, c_float, c_int, c_int16, c_int64, c_size_t, c_uint8, c_uint64
from typing import List, Optional, Tuple

import numpy as np

from . import _lib
from .errors import check

_declared = False


def _pose_lib() -> ctypes.CDLL:
    global _declared
    lib = _lib.lib()
    if not _declared:
        if not hasattr(lib, "rf_pose_arrays_create"):
            raise OSError(f"{_lib.path()}: no rf_pose_arrays_create (a libreflecta without "
                          "the live solve for bindings)")
        v = ctypes.c_void_p
        lib.rf_pose_arrays_create.restype = c_int
        lib.rf_pose_arrays_create.argtypes = [POINTER(v), c_char_p, c_int, c_int]
        lib.rf_pose_arrays_bones.restype = c_size_t
        lib.rf_pose_arrays_bones.argtypes = [v]
        lib.rf_pose_arrays_name.restype = c_char_p
        lib.rf_pose_arrays_name.argtypes = [v, c_size_t]
        lib.rf_pose_arrays_rig.restype = None
        lib.rf_pose_arrays_rig.argtypes = [v, v, v, v]
        lib.rf_pose_arrays_update.restype = c_int
        lib.rf_pose_arrays_update.argtypes = [v, c_int64, c_size_t, v, v, v, v, v, v, c_uint64,
                                              v, v]
        lib.rf_pose_arrays_body.restype = c_uint64
        lib.rf_pose_arrays_body.argtypes = [v]
        lib.rf_pose_arrays_reset.restype = None
        lib.rf_pose_arrays_reset.argtypes = [v]
        lib.rf_pose_arrays_free.restype = None
        lib.rf_pose_arrays_free.argtypes = [v]
        _declared = True
    return lib


def _ptr(a: Optional[np.ndarray]) -> Optional[int]:
    return None if a is None else a.ctypes.data


class LiveSolver:
    """A live solver onto ``rig`` ("kinect", "mecanim", "mixamo") for Kinect v2 frames."""

    def __init__(self, rig: str = "mecanim", mirror: bool = False, foot_lock: bool = True):
        lib = _pose_lib()
        h = ctypes.c_void_p()
        check(lib.rf_pose_arrays_create(ctypes.byref(h), rig.encode(), int(mirror),
                                        int(foot_lock)))
        self._h: Optional[int] = h.value
        self._lib = lib
        self.rig_name = rig
        self._root = np.zeros(3, dtype=np.float32)
        self._local = np.zeros((self.bone_count, 4), dtype=np.float32)

    @property
    def bone_count(self) -> int:
        return int(self._lib.rf_pose_arrays_bones(self._handle()))

    @property
    def bone_names(self) -> List[str]:
        return [self._lib.rf_pose_arrays_name(self._handle(), i).decode()
                for i in range(self.bone_count)]

    @property
    def body_id(self) -> int:
        """The tracking id being solved (0 before the first body)."""
        return int(self._lib.rf_pose_arrays_body(self._handle()))

    def rig(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(parents int16 (K,), offsets float32 (K, 3) metres, end_sites bool (K,)): the rig
        refitted to the performer so far."""
        k = self.bone_count
        parents = np.empty(k, dtype=np.int16)
        offsets = np.empty((k, 3), dtype=np.float32)
        end = np.empty(k, dtype=np.uint8)
        self._lib.rf_pose_arrays_rig(self._handle(), _ptr(parents), _ptr(offsets), _ptr(end))
        return parents, offsets, end.view(np.bool_)

    def update(self, t_us: int, ids, positions, tracking=None, orientations=None,
               body_states=None, hand_states=None,
               body_id: int = 0) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """Feeds one frame of B bodies: ``ids`` (B,), ``positions`` (B, 25, 3) metres in
        camera space (NaN: not there), ``tracking`` (B, 25) TrackingState, ``orientations``
        (B, 25, 4) x y z w (NaN: none), ``body_states`` (B,), ``hand_states`` (B, 2).
        Solves ``body_id`` (0: the first tracked body). Returns (root (3,), rotations (K, 4)
        x y z w) as new arrays, or None when the frame has no such body. Raises
        ``ReflectaError``."""
        ids = np.ascontiguousarray(ids, dtype=np.uint64).reshape(-1)
        b = len(ids)
        pos = np.ascontiguousarray(positions, dtype=np.float32).reshape(b, 25, 3)

        def opt(a, dtype, shape):
            return None if a is None else np.ascontiguousarray(a, dtype=dtype).reshape(shape)

        tr = opt(tracking, np.uint8, (b, 25))
        rot = opt(orientations, np.float32, (b, 25, 4))
        bs = opt(body_states, np.uint8, (b,))
        hs = opt(hand_states, np.uint8, (b, 2))
        if self._local.shape[0] != self.bone_count:
            self._local = np.zeros((self.bone_count, 4), dtype=np.float32)
        rc = self._lib.rf_pose_arrays_update(self._handle(), int(t_us), b, _ptr(ids), _ptr(bs),
                                             _ptr(hs), _ptr(pos), _ptr(rot), _ptr(tr),
                                             int(body_id), _ptr(self._root), _ptr(self._local))
        check(rc)
        if rc == 0:
            return None
        return self._root.copy(), self._local.copy()

    def reset(self) -> None:
        """Forgets the performer: the next frame starts over."""
        self._lib.rf_pose_arrays_reset(self._handle())

    def _handle(self) -> int:
        if self._h is None:
            raise ValueError("the solver is closed")
        return self._h

    def close(self) -> None:
        if self._h is not None:
            self._lib.rf_pose_arrays_free(self._h)
            self._h = None

    def __enter__(self) -> "LiveSolver":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


__all__ = ["LiveSolver"]
