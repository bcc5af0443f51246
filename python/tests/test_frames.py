"""The RotorPy <-> uav-erg frame conversion (uav_erg.frames): round trips, a known
rotation, and that rotating a vector commutes with the conversion."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from uav_erg import frames


def test_round_trips_are_exact():
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        v = rng.normal(size=3)
        assert np.array_equal(frames.quat_to_rotorpy(frames.quat_from_rotorpy(q)), q)
        assert np.array_equal(frames.quat_from_rotorpy(frames.quat_to_rotorpy(q)), q)
        assert np.array_equal(frames.vec(frames.vec(v)), v)
        x = np.concatenate([rng.normal(size=6), q, rng.normal(size=3)])
        assert np.array_equal(frames.state_from_rotorpy(frames.state_to_rotorpy(x)), x)


def test_known_rotation():
    """RotorPy's +90 deg yaw (about z up: x -> y, the nose to the left) is uav-erg's -90 deg
    (about z down: the nose to the left is -y in the FRD/NED-like world)."""
    q_rp = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])  # [x, y, z, w]
    q = frames.quat_from_rotorpy(q_rp)
    assert np.allclose(q, [np.cos(-np.pi / 4), 0.0, 0.0, np.sin(-np.pi / 4)])
    # the nose (body x) points along RotorPy +y = uav-erg -y
    assert np.allclose(frames.rotation_matrix(q) @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0])
    assert frames.yaw_from_rotorpy(np.pi / 2) == -np.pi / 2
    # up in RotorPy is -z here; a point 2 m up and 1 m left is (0, -1, -2)
    assert np.array_equal(frames.vec([0.0, 1.0, 2.0]), [0.0, -1.0, -2.0])


def test_rotation_commutes_with_the_conversion():
    """R_ours(q_ours) F v == F R_rotorpy(q_rotorpy) v for body vectors v (RotorPy's
    attitude matrix from scipy, scalar last)."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        q_rp = Rotation.random(random_state=rng).as_quat()  # [x, y, z, w]
        v = rng.normal(size=3)
        lhs = frames.rotation_matrix(frames.quat_from_rotorpy(q_rp)) @ frames.vec(v)
        rhs = frames.vec(Rotation.from_quat(q_rp).as_matrix() @ v)
        assert np.allclose(lhs, rhs, atol=1e-12)
