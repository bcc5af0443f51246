"""The controller FMU's rotor outputs (issue 20, SPEC section 16) fly the paper flight:
the plant applies the rotor speed commands w_cmd_1..4, not T and tau.

The plant here is the plant FMU (the ideal rigid body of eq. 2) behind a small rotor
layer in numpy (`RotorPlant`): PX4 quad-X rotors with the controller's rotor
parameters, first-order motors w' = (w_cmd - w) / tau_m integrated exactly over each
communication step (the harness's `quad::motor`: the mean of w^2 over the step),
rotor forces eta_i k_f w_i^2 (eta_i the rotor's true efficiency) and the wrench
(T, tau) = A f through the quad-X effectiveness, handed to the plant FMU. The plant has
no drag, so the flights with health estimation tell the controller k_d = c_D = 0 (its
estimator's drag model must be the plant's).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import MEASURED, PAIRS

import closed_loop as cl

ROTOR_OUTPUTS = [f"w_cmd_{i}" for i in range(1, 5)] + [f"rotor_health_{i}" for i in range(1, 5)] \
    + ["unallocated_T", "unallocated_tau_x", "unallocated_tau_y", "unallocated_tau_z"]
ROTOR_FAULTS = [f"rotor_fault_{i}" for i in range(1, 5)]
#: PX4 quad-X (FRD): hub direction and spin sense of rotors 1..4 (uav_erg::rotors::QUAD_X)
H = 1.0 / math.sqrt(2.0)
QUAD_X = [((H, H), 1.0), ((-H, -H), 1.0), ((H, -H), -1.0), ((-H, H), -1.0)]
R_STAR = np.array([0.0, 80.0, 0.0])
NO_DRAG = {"k_d": 0.0, "c_d_z": 0.0}


def effectiveness(arm: float, k_f: float, k_m: float) -> np.ndarray:
    """(T, tau_x, tau_y, tau_z) = A f, f the rotor forces (SPEC section 12)."""
    a = np.zeros((4, 4))
    for i, ((dx, dy), s) in enumerate(QUAD_X):
        a[:, i] = [1.0, -arm * dy, arm * dx, s * k_m / k_f]
    return a


class RotorPlant:
    """The plant FMU driven by four rotors (module doc); `eta(t)` the true efficiencies."""

    def __init__(self, fmu: cl.Fmu, p: dict, eta):
        self.fmu, self.eta = fmu, eta
        self.k_f, self.tau_m = p["k_f"], p["tau_m"]
        self.a = effectiveness(p["arm_m"], p["k_f"], p["k_m"])
        self.w = None  # motor speeds (None: at their first command, a hover start)
        self.vr = fmu.refs(cl.COMMAND)

    def step(self, t: float, h: float, w_cmd: np.ndarray) -> np.ndarray:
        """Advance [t, t + h) with the commands held; the wrench applied."""
        w0 = w_cmd if self.w is None else self.w
        d = w0 - w_cmd
        if self.tau_m > 0.0:
            x = h / self.tau_m
            e, g1, g2 = math.exp(-x), -math.expm1(-x) / x, -math.expm1(-2.0 * x) / (2.0 * x)
        else:
            e = g1 = g2 = 0.0
        w_sq_mean = w_cmd * w_cmd + 2.0 * w_cmd * d * g1 + d * d * g2
        self.w = w_cmd + d * e
        wrench = self.a @ (self.eta(t) * self.k_f * w_sq_mean)
        self.fmu.set_reals(self.vr, wrench.tolist())
        self.fmu.do_step(t, h)
        return wrench


def fly_rotors(version: str, duration: float, params: dict | None = None, eta=None,
               step: float = 1e-3, plant_tau_m: float | None = None,
               reference=cl.PAPER_REFERENCE):
    """The paper flight with the rotor plant: rows as cl.COLUMNS (the controller's
    outputs; T, tau the ERG's command), the rotor outputs, the rotor faults and the
    wrench the rotors applied, one row per communication point 0..=n. The plant's
    motors have the controller's `tau_m` unless `plant_tau_m` is given."""
    controller_fmu, plant_fmu = PAIRS[version]
    params = dict(params or {})
    p = {**cl.start_values(controller_fmu), **params}
    eta = eta or (lambda t: np.ones(4))
    plant = cl.Fmu(plant_fmu, "rotor-plant")
    ctrl = cl.Fmu(controller_fmu, "rotor-controller")
    try:
        plant.start()
        x = plant.get(cl.STATE)
        ctrl.start(params, {**dict(zip(cl.STATE, x)), **dict(zip(cl.REFERENCE, reference))})
        rp = RotorPlant(plant, {**p, "tau_m": p["tau_m"] if plant_tau_m is None else plant_tau_m}, eta)
        x_vr, state_vr = ctrl.refs(cl.STATE), plant.refs(cl.STATE)
        out_vr, rot_vr = ctrl.refs(cl.OUTPUTS), ctrl.refs(ROTOR_OUTPUTS)
        int_vr = ctrl.refs(["active_constraint"] + ROTOR_FAULTS)
        rows, rotors, faults, applied = [], [], [], []
        for k in range(round(duration / step) + 1):
            t = k * step
            ctrl.set_reals(x_vr, x)
            ctrl.do_step(t, step)
            out = ctrl.get_reals(out_vr)
            rot = ctrl.get_reals(rot_vr)
            ints = ctrl.get_ints(int_vr)
            applied.append(rp.step(t, step, np.array(rot[:4])))
            rows.append([t, *x, *reference, *out, ints[0]])
            rotors.append(rot)
            faults.append(ints[1:])
            x = plant.get_reals(state_vr)
    finally:
        ctrl.close()
        plant.close()
    return np.array(rows), np.array(rotors), np.array(faults), np.array(applied), p


def rcol(rotors: np.ndarray, name: str) -> np.ndarray:
    return rotors[:, ROTOR_OUTPUTS.index(name)]


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_rotor_commands_fly_the_paper_flight_within_the_rotor_limits(version):
    t0 = time.perf_counter()
    rows, rotors, faults, applied, p = fly_rotors(version, 36.0)
    wall = time.perf_counter() - t0
    s = cl.summary(rows, PAIRS[version][0])
    w = rotors[:, :4]
    MEASURED[f"rotor_flight_{version}"] = {
        **s, "wall_clock_s": wall,
        "w_cmd_min": float(w.min()), "w_cmd_max": float(w.max()),
        "max_applied_thrust_N": float(applied[:, 0].max()),
        "max_applied_torque_Nm": float(np.linalg.norm(applied[:, 1:], axis=1).max()),
    }
    # the goal is reached within the duration, no constraint violated (the checks of
    # test_closed_loop's paper flight, on the controller's outputs)
    assert s["reached"], s
    assert np.linalg.norm(np.array(s["final_position"]) - R_STAR) < 0.1, s
    assert s["violations"] == {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}, s
    assert 0.0 < s["min_obstacle_distance_m"] < 5.0, s
    # ... and on the wrench the rotors applied
    assert applied[:, 0].max() <= p["T_max"]
    assert np.linalg.norm(applied[:, 1:], axis=1).max() <= p["tau_max"]
    # the rotor commands stay within the rotor limits and produce the demand
    assert np.all((w >= p["w_min"]) & (w <= p["w_max"])), (w.min(), w.max())
    unallocated = rotors[:, ROTOR_OUTPUTS.index("unallocated_T"):]
    assert np.abs(unallocated).max() < 1e-9
    # estimation off: the health outputs are 1, no fault
    assert np.all(rotors[:, 4:8] == 1.0) and not faults.any()


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_rotor_at_70_percent_is_detected_and_the_flight_keeps_walls_and_spheres(version):
    t_fault = 2.0
    eta = lambda t: np.array([0.7 if t >= t_fault else 1.0, 1.0, 1.0, 1.0])
    t0 = time.perf_counter()
    rows, rotors, faults, applied, p = fly_rotors(
        version, 36.0, {"health_estimation": 1, **NO_DRAG}, eta)
    wall = time.perf_counter() - t0
    s = cl.summary(rows, PAIRS[version][0])
    t = cl.col(rows, "t")
    h1 = rcol(rotors, "rotor_health_1")
    detected = np.nonzero(faults[:, 0])[0]
    assert len(detected), "rotor 1's fault was not detected"
    t_detect = t[detected[0]]
    after = t >= t_fault + 1.0
    MEASURED[f"rotor_fault_flight_{version}"] = {
        **s, "wall_clock_s": wall, "detected_after_s": float(t_detect - t_fault),
        "rotor_health_1_final": float(h1[-1]),
        "rotor_health_others_min": float(rotors[:, 5:8].min()),
    }
    # healthy before the fault: no detection, the estimate inside its band
    assert np.all(faults[t < t_fault] == 0)
    assert h1[t < t_fault].min() > 0.95
    # rotor 1 leaves its band (relative health below 1 - 0.15) and is detected, within
    # half a second; the estimate settles near 0.7; the others stay healthy
    assert 0.0 < t_detect - t_fault < 0.5, t_detect
    assert faults[detected[0]:, 0].all()  # latched
    assert h1[after].max() < 0.85 and abs(h1[-1] - 0.7) < 0.05, (h1[after].max(), h1[-1])
    assert not faults[:, 1:].any() and rotors[:, 5:8].min() > 0.95
    # the allocation compensates: rotor 1 is commanded more than the others in hover
    w = rotors[:, :4]
    assert w[-1, 0] > 1.1 * w[-1, 1:].max()
    assert np.all((w >= p["w_min"]) & (w <= p["w_max"]))
    # the flight keeps the walls and the spheres, and still reaches the goal
    assert s["violations"]["wall"] == 0 and s["violations"]["obstacle"] == 0, s
    assert s["min_obstacle_distance_m"] > 0.0 and s["min_wall_distance_m"] > 0.0, s
    assert s["reached"], s


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_a_serialized_fmu_state_carries_the_health_estimate(version):
    """Serialize the controller mid-fault (estimator running, before and after the
    detection), restore it and replay the same measurements: the rotor outputs and
    detections repeat bit for bit."""
    controller_fmu, plant_fmu = PAIRS[version]
    params = {"health_estimation": 1, **NO_DRAG}
    p = {**cl.start_values(controller_fmu), **params}
    eta = lambda t: np.array([0.7 if t >= 0.2 else 1.0, 1.0, 1.0, 1.0])
    plant = cl.Fmu(plant_fmu, "state-plant")
    ctrl = cl.Fmu(controller_fmu, "state-controller")
    try:
        plant.start()
        x = plant.get(cl.STATE)
        ctrl.start(params, {**dict(zip(cl.STATE, x)), **dict(zip(cl.REFERENCE, cl.PAPER_REFERENCE))})
        rp = RotorPlant(plant, p, eta)
        rot_vr, int_vr = ctrl.refs(ROTOR_OUTPUTS), ctrl.refs(ROTOR_FAULTS)
        h, k_save, n = 1e-3, 300, 700
        xs, outs, saved = [], [], None
        for k in range(n):
            if k == k_save:
                saved = ctrl.serialize_state(ctrl.get_state())
            xs.append(list(x))
            ctrl.set(dict(zip(cl.STATE, x)))
            ctrl.do_step(k * h, h)
            rot = ctrl.get_reals(rot_vr)
            outs.append(rot + ctrl.get_ints(int_vr))
            rp.step(k * h, h, np.array(rot[:4]))
            x = plant.get(cl.STATE)
        # saved while the estimate moves, before the detection
        assert outs[k_save][4] < 0.95 and outs[k_save][12] == 0
        assert outs[-1][12] == 1  # rotor 1 detected by the end
        ctrl.set_state(ctrl.deserialize_state(saved))
        again = []
        for k in range(k_save, n):
            ctrl.set(dict(zip(cl.STATE, xs[k])))
            ctrl.do_step(k * h, h)
            again.append(ctrl.get_reals(rot_vr) + ctrl.get_ints(int_vr))
        assert again == outs[k_save:]
    finally:
        ctrl.close()
        plant.close()
