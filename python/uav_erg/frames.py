"""RotorPy <-> uav-erg frames, written once.

RotorPy: world z up (x, y, z = up), body FLU (forward, left, up), quaternion
``[x, y, z, w]`` (scalar last), body -> world. uav-erg (SPEC): world z down, body
FRD (forward, right, down), Hamilton quaternion ``[w, x, y, z]`` (scalar first),
body -> world.

Both the world and the body frames are mapped by the rotation of pi about x,
``F = diag(1, -1, -1)`` (its own inverse): a world vector ``v`` maps to ``F v``, a body
vector likewise, and the attitude ``R`` to ``F R F``. For the quaternion this is
``q_x (x) q (x) q_x^*`` with ``q_x = (0, 1, 0, 0)``: the scalar and x parts stay, the y
and z parts change sign. Collective thrust is the same number in both (RotorPy's
``cmd_thrust`` pushes along body +z up, uav-erg's T along body -z down, the same
physical direction); body moments map as body vectors.
"""

from __future__ import annotations

import numpy as np

F = np.diag([1.0, -1.0, -1.0])
"""The rotation of pi about x: RotorPy world/body <-> uav-erg world/body (self-inverse)."""


def vec(v) -> np.ndarray:
    """A world or body vector (position, velocity, angular rate, moment, wind), either way."""
    v = np.asarray(v, dtype=np.float64)
    return np.array([v[0], -v[1], -v[2]])


def quat_from_rotorpy(q_xyzw) -> np.ndarray:
    """RotorPy ``[x, y, z, w]`` (FLU body -> z-up world) -> uav-erg ``[w, x, y, z]``
    (FRD body -> z-down world)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=np.float64)
    return np.array([w, x, -y, -z])


def quat_to_rotorpy(q_wxyz) -> np.ndarray:
    """uav-erg ``[w, x, y, z]`` -> RotorPy ``[x, y, z, w]`` (inverse of :func:`quat_from_rotorpy`)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=np.float64)
    return np.array([x, -y, -z, w])


def yaw_from_rotorpy(yaw: float) -> float:
    """RotorPy's yaw (about z up) -> uav-erg's phi (about z down)."""
    return -float(yaw)


def state_from_rotorpy(state: dict) -> np.ndarray:
    """A RotorPy state dict (``x``, ``v``, ``q``, ``w``) -> uav-erg's 13 numbers
    ``p, v, q (scalar first), omega``."""
    return np.concatenate([vec(state["x"]), vec(state["v"]), quat_from_rotorpy(state["q"]), vec(state["w"])])


def state_to_rotorpy(x) -> dict:
    """uav-erg's 13 numbers -> a RotorPy state dict (``x``, ``v``, ``q``, ``w``)."""
    x = np.asarray(x, dtype=np.float64)
    return {"x": vec(x[0:3]), "v": vec(x[3:6]), "q": quat_to_rotorpy(x[6:10]), "w": vec(x[10:13])}


def rotation_matrix(q_wxyz) -> np.ndarray:
    """R(q) for a scalar-first unit quaternion (body -> world), for checks."""
    w, x, y, z = np.asarray(q_wxyz, dtype=np.float64)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
