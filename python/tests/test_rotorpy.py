"""The ERG flies the paper scenario in RotorPy's Environment (its Multirotor with
rotor dynamics and aerodynamic drag, cmd_ctbm): reached, and no sample of RotorPy's
trajectory with the vehicle's ball (radius 0.25 m) across the paper's wall or into
its sphere (distances computed here from RotorPy's positions).

RotorPy integrates each 1 ms step with scipy's RK45 (2-8 ms of wall clock per step
here): the whole 40 s flight takes minutes, so it runs when UAV_ERG_ROTORPY_FULL=1
(`UAV_ERG_ROTORPY_FULL=1 bash scripts/test-python.sh -k rotorpy`); CI flies its first 3 s
and checks them against the core's ideal plant."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("rotorpy")

import uav_erg
from uav_erg import frames
from uav_erg import rotorpy as urp

from conftest import PAPER

T_FINAL = 40.0  # the ideal plant reaches r* at ~34 s
FULL = os.environ.get("UAV_ERG_ROTORPY_FULL") == "1"


@pytest.fixture(scope="module")
def flight():
    s = uav_erg.Scenario.from_file(PAPER)
    return s, urp.fly(s, t_final=T_FINAL)


def test_first_seconds_follow_the_ideal_plant():
    """3 s in RotorPy without aerodynamics (aero=False: rigid body + 1 ms motor lag)
    against the same 3 s on the core's ideal plant (eq. 2): the frames, signs and units
    of the conversion are right if the two paths agree to centimetres. (With RotorPy's
    drag on, the vehicle lags the ideal one by ~1.3 m after 3 s.)"""
    s = uav_erg.Scenario.from_file(PAPER)
    res = urp.fly(s, t_final=3.0, aero=False)
    x = np.array([frames.vec(p) for p in res["state"]["x"]])
    ideal = uav_erg.fly(s)["trajectory"]
    n = 3001  # RotorPy's clock adds 1 ms steps in floating point: 3001 or 3002 samples
    assert len(x) >= n
    x = x[:n]
    p_ideal = np.column_stack([ideal["p_x"][:n], ideal["p_y"][:n], ideal["p_z"][:n]])
    dev = np.linalg.norm(x - p_ideal, axis=1)
    assert p_ideal[-1, 1] > 0.3  # it has moved towards the goal (+y) ...
    assert dev.max() < 0.05, dev.max()  # ... along the same path
    yaw = np.array([frames.quat_from_rotorpy(q) for q in res["state"]["q"][:n]])
    q_ideal = np.column_stack([ideal[c][:n] for c in ("q_w", "q_x", "q_y", "q_z")])
    assert np.abs(np.abs(np.sum(yaw * q_ideal, axis=1)) - 1).max() < 1e-3  # same attitude


def test_params_are_the_paper_vehicle():
    s = uav_erg.Scenario.from_file(PAPER)
    p = urp.rotorpy_params(s)
    assert p["mass"] == 2.0 and (p["Ixx"], p["Iyy"], p["Izz"]) == (0.0082, 0.0082, 0.0164)
    t_max = 4 * p["k_eta"] * p["rotor_speed_max"] ** 2
    assert t_max == pytest.approx(39.24, rel=1e-12)  # the scenario's T_max
    assert np.linalg.norm(p["rotor_pos"]["r1"]) == pytest.approx(s.to_dict()["rotors"]["arm_m"])


@pytest.mark.skipif(not FULL, reason="the 40 s RotorPy flight takes minutes: UAV_ERG_ROTORPY_FULL=1")
def test_paper_flight_in_rotorpy_is_safe_and_reaches(flight):
    s, res = flight
    d = s.to_dict()
    x = np.array([frames.vec(p) for p in res["state"]["x"]])  # uav-erg frame
    t = res["time"]
    assert t[-1] == pytest.approx(T_FINAL, abs=2e-3)
    radius = s.bounding_radius
    (wall,), (sphere,) = d["walls"], d["spheres"]
    c = np.array(wall["c"])
    wall_dist = (x @ c + wall["d"]) / np.linalg.norm(c) - radius
    sphere_dist = np.linalg.norm(x - np.array(sphere["center"]), axis=1) - sphere["R"] - radius
    assert (wall_dist < 0).sum() == 0 and (sphere_dist < 0).sum() == 0, (wall_dist.min(), sphere_dist.min())
    # the flight passes the sphere closely enough that the check means something
    assert sphere_dist.min() < 5.0
    r, _ = s.reference_at(T_FINAL)
    err = np.linalg.norm(x - np.array(r), axis=1)
    assert err[-1] < d["tolerance_m"], err[-1]
    inside = err < d["tolerance_m"]
    k = len(inside) - np.argmin(inside[::-1])  # first sample after which it stays inside
    print(f"RotorPy paper flight: reached at {t[k]:.3f} s, min wall {wall_dist.min():.3f} m, "
          f"min sphere {sphere_dist.min():.3f} m, max thrust {np.max(res['control']['cmd_thrust']):.2f} N")
    assert t[k] <= T_FINAL - 1.0  # inside the tolerance for the last second at least
    # the commands stayed inside the paper's limits
    assert np.max(res["control"]["cmd_thrust"]) <= d["limits"]["T_max"]
    assert np.max(np.linalg.norm(res["control"]["cmd_moment"], axis=1)) <= d["limits"]["tau_max"] + 1e-12


def test_controller_checks_its_rate():
    s = uav_erg.Scenario.paper()
    ctl = urp.ERGController(s)
    st = frames.state_to_rotorpy(s.initial_state())
    ctl.update(0.0, st, {})
    with pytest.raises(ValueError, match="sim_rate = 1000"):
        ctl.update(0.01, st, {})
