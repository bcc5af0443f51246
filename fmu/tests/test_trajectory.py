"""The controller FMU with the trajectory margins (`dsm = 1`) flies the paper
scenario in fmpy (ideal plant FMU, 1 ms) with zero violations, faster than with the
Lyapunov margins; `dsm` outside {0, 1} is refused."""

import tomllib

import numpy as np
import pytest
from conftest import CONTROLLER, MEASURED, PLANT, REPO, baseline

import closed_loop as cl

# the ERG tuning of scenarios/paper_trajectory.toml (one source for Rust and FMU)
_ERG = tomllib.loads((REPO / "scenarios" / "paper_trajectory.toml").read_text())["erg"]
TRAJECTORY = {
    "dsm": 1,
    "horizon_s": _ERG["horizon_s"],
    "kappa_terminal": _ERG["kappa_terminal"],
    "kappa_w": _ERG["kappa_w"],
    "kappa_theta": _ERG["kappa_theta"],
    "kappa_tau": _ERG["kappa_tau"],
    "kappa_T": _ERG["kappa_t"],
    "kappa_wall": _ERG["kappa_wall"],
    "kappa_obs": _ERG["kappa_obs"],
}


def test_trajectory_margins_fly_the_paper_scenario_safely_and_faster():
    rows = cl.fly(CONTROLLER, PLANT, 40.0, 1e-3, controller_params=TRAJECTORY)
    s = cl.summary(rows, CONTROLLER, TRAJECTORY)
    MEASURED["paper_flight_fmu_dsm1"] = s
    assert s["violations"] == {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}, s
    assert s["reached"], s
    assert s["max_thrust_N"] <= 39.24 and s["max_torque_Nm"] <= 0.2, s
    assert s["max_attitude_error_deg"] <= 35.0, s
    assert 0.0 < s["min_obstacle_distance_m"] < 5.0, s
    # position only (cl.summary does not check the yaw): the Rust run reaches r* in
    # ~18 s with the yaw; the Lyapunov margins' FMU flight takes ~34 s
    assert s["time_to_goal_s"] <= 20.0, s
    lyap = cl.summary(baseline(60.0), CONTROLLER)
    assert s["time_to_goal_s"] < lyap["time_to_goal_s"] - 10.0, (s, lyap)
    # the terminal condition's code is one of the documented active codes
    active = set(np.unique(cl.col(rows, "active_constraint")).astype(int))
    assert active <= {1, 2, 3, 4, 11, 21}, active


@pytest.mark.parametrize("code", [-1, 2])
def test_dsm_out_of_range_is_refused(code):
    c = cl.Fmu(CONTROLLER, "bad-dsm")
    try:
        with pytest.raises(Exception):
            c.start({"dsm": code})
    finally:
        c.close()
