"""The controller FMU with only the margin kind changed (`dsm = 1` trajectory margins,
`dsm = 2` trajectory margins with the verified jump; every kappa at its start 0 = the
kind's default, `uav_erg::params::MarginKappas`) flies the paper scenario in fmpy
(ideal plant FMU, 1 ms), FMI 2.0 and 3.0, with zero violations and reaches the goal no
later than with `dsm = 0` (issue 21 point 5); `dsm` outside {0, 1, 2} is refused; the
serialized state replays a `dsm = 2` flight exactly."""

import numpy as np
import pytest
from conftest import MEASURED, PAIRS

import closed_loop as cl

NO_VIOLATION = {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}

#: flight length of the dsm = 1, 2 runs [s]: they reach the goal in ~18 s and ~12 s
#: (the Lyapunov one, flown 60 s by the session fixtures, in ~34 s)
FLIGHT_S = 25.0


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("dsm", [1, 2])
def test_only_the_margin_kind_set_flies_the_paper_no_later_than_lyapunov(version, dsm, request):
    controller, plant = PAIRS[version]
    params = {"dsm": dsm}  # nothing else: every kappa at its start (the kind's default)
    lyap_rows = request.getfixturevalue({"fmi2": "paper_flight", "fmi3": "paper_flight3"}[version])
    lyap = cl.summary(lyap_rows, controller)
    rows = cl.fly(controller, plant, FLIGHT_S, 1e-3, controller_params=params)
    s = cl.summary(rows, controller, params)
    MEASURED[f"paper_flight_fmu_{version}_dsm{dsm}"] = s
    MEASURED[f"paper_flight_fmu_{version}_dsm0"] = lyap
    print(f"{version}: time to goal dsm = 0: {lyap['time_to_goal_s']} s, "
          f"dsm = {dsm}: {s['time_to_goal_s']} s")
    assert lyap["reached"] and lyap["violations"] == NO_VIOLATION, lyap
    assert s["violations"] == NO_VIOLATION, s
    assert s["reached"], s
    assert s["max_thrust_N"] <= 39.24 and s["max_torque_Nm"] <= 0.2, s
    assert s["max_attitude_error_deg"] <= 35.0, s
    assert s["min_obstacle_distance_m"] > 0.0, s
    assert s["time_to_goal_s"] <= lyap["time_to_goal_s"], (s, lyap)
    # the margins that bind are documented active codes (4: the terminal condition)
    active = set(np.unique(cl.col(rows, "active_constraint")).astype(int))
    assert active <= {1, 2, 3, 4, 11, 21}, active


def test_a_given_kappa_wins_over_the_kinds_default():
    # dsm = 1 with the Lyapunov margins' kappa_w (0.5) set explicitly moves w far slower
    # than dsm = 1 alone (kappa_w start 0: the trajectory default, 30)
    controller, plant = PAIRS["fmi2"]
    alone = cl.col(cl.fly(controller, plant, 4.0, 1e-3, controller_params={"dsm": 1}), "w_y")
    given = cl.col(cl.fly(controller, plant, 4.0, 1e-3,
                          controller_params={"dsm": 1, "kappa_w": 0.5}), "w_y")
    assert given[-1] < 0.5 * alone[-1], (given[-1], alone[-1])


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_serialized_state_replays_a_verified_jump_flight(version):
    # the verified jump keeps a carrot and a sample count between jumps: the FMU state
    # carries them, so a restored instance (same or fresh) flies the same samples
    controller, plant = PAIRS[version]
    params = {"dsm": 2}
    sim = cl.CoSimulation(controller, plant, controller_params=params, name="a")
    try:
        sim.run(3.003)  # mid-way between two jump samples
        saved = sim.get_state()
        blobs = (sim.controller.serialize_state(saved[0]), sim.plant.serialize_state(saved[1]))
        first = sim.run(2.0)
        sim.set_state(saved)
        again = sim.run(2.0)
        sim.free_state(saved)
    finally:
        sim.close()
    other = cl.CoSimulation(controller, plant, controller_params=params, name="b")
    try:
        other.set_state((other.controller.deserialize_state(blobs[0]),
                         other.plant.deserialize_state(blobs[1]), saved[2], saved[3]))
        fresh = other.run(2.0)
    finally:
        other.close()
    assert np.ptp(cl.col(first, "w_y")) > 1.0  # the reference did move
    assert np.array_equal(first, again)
    assert np.array_equal(first, fresh)


@pytest.mark.parametrize("code", [-1, 3])
def test_dsm_out_of_range_is_refused(code):
    c = cl.Fmu(PAIRS["fmi2"][0], "bad-dsm")
    try:
        with pytest.raises(Exception):
            c.start({"dsm": code})
    finally:
        c.close()
