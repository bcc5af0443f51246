"""The SSP system file target/fmu/uav_erg_closed_loop.ssp in fmpy and in libcosim."""

import shutil

import numpy as np
import pytest
from conftest import CONTROLLER, MEASURED, fmu_dir

import closed_loop as cl
import cosim
from conftest import PAIRS
from fmpy import read_model_description as md

SSP = fmu_dir() / "uav_erg_closed_loop.ssp"
NO_VIOLATION = {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}
WIRING = sorted([("plant", a, "controller", a) for a in cl.STATE]
                + [("controller", a, "plant", a) for a in cl.COMMAND])


@pytest.fixture(scope="module")
def ssp_in_fmpy():
    fmus, conns, params, root = cosim.read_ssp_fmpy(SSP)
    yield fmus, conns, params
    shutil.rmtree(root, ignore_errors=True)


def test_ssp_wires_plant_state_to_controller_and_command_to_plant(ssp_in_fmpy):
    _, conns, params = ssp_in_fmpy
    assert conns == WIRING
    # the paper scenario: every parameter at the table's start value, but the
    # controller waits for the first measurement (masters without initial value
    # propagation: fmpy simulate_ssp)
    start = cl.start_values(CONTROLLER)
    assert start["hold_until_measured"] == 0
    assert params["controller"] == {k: v for k, v in start.items()
                                    if k in params["controller"]} | {"hold_until_measured": 1}
    assert set(params["controller"]) == {v.name for v in md(CONTROLLER).modelVariables
                                         if v.causality == "parameter"}
    assert params["controller"]["sphere1_R"] == 8.0 and params["controller"]["n_walls"] == 1
    assert params["plant"]["m"] == 2.0


def test_ssp_in_fmpy_flies_the_paper_flight(ssp_in_fmpy, paper_flight):
    """fmpy reads the SSP (SSD, connections, parameter sets); the FMUs from its
    resources fly the loop the SSD wires, with its parameter sets."""
    fmus, conns, params = ssp_in_fmpy
    assert conns == WIRING  # the loop cl.fly runs
    rows = cl.fly(fmus["controller"], fmus["plant"], 60.0, 1e-3,
                  controller_params=params["controller"], plant_params=params["plant"])
    s = cl.summary(rows, fmus["controller"])
    MEASURED["paper_flight_ssp_fmpy"] = s
    assert s["reached"] and s["violations"] == NO_VIOLATION, s
    np.testing.assert_array_equal(rows, paper_flight)  # the same FMUs, parameters, loop


def ssp_parameter_set():
    """The SSP's own parameter sets (the .ssv files its SSD binds to each component)
    as the one `fmpy.ssp.simulation.simulate_ssp` takes: fmpy 0.3.32's master does not
    apply the SSD's ParameterBindings, it applies `parameter_set`, names prefixed by
    the component (`controller.kp`)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(str(SSP))
    return ParameterSet(name="paper", parameters=[
        Parameter(name=f"{c.name}.{p.name}", type=p.type, value=p.value)
        for c in ssd.system.elements for b in c.parameterBindings
        for ps in b.parameterValues for p in ps.parameters])


def simulate_ssp_rows(duration, step=1e-3, parameter_set=None) -> np.ndarray:
    """`simulate_ssp` of the SSP as rows of cl.COLUMNS: the plant state and the
    controller outputs of each macro step (fmpy records the values after the step; the
    reference r, phi is no connector, it keeps its start value, the paper's goal)."""
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(SSP), stop_time=duration, step_size=step,
                       parameter_set=parameter_set)
    cols = {"t": res["time"], "active_constraint": res["controller.active_constraint"]}
    cols.update({a: res[f"plant.{a}"] for a in cl.STATE})
    cols.update({a: res[f"controller.{a}"] for a in cl.OUTPUTS})
    cols.update({a: np.full(len(res), v) for a, v in zip(cl.REFERENCE, cl.PAPER_REFERENCE)})
    return np.column_stack([np.asarray(cols[c], dtype=float) for c in cl.COLUMNS])


def test_fmpy_simulate_ssp_needs_the_parameter_set_for_its_zero_connectors():
    """fmpy 0.3.32's own SSP master sets every connector to 0.0 and steps every
    component before it applies any connection (no initial value propagation), so
    the controller's first doStep sees the all-zero measured state (q = 0). Without
    the SSP's parameter set (fmpy ignores the SSD's ParameterBindings) the controller
    keeps `hold_until_measured = 0` and rejects it, as it should."""
    from fmpy.ssp.simulation import simulate_ssp

    with pytest.raises(Exception, match="fmi2DoStep failed"):
        simulate_ssp(str(SSP), stop_time=0.002, step_size=1e-3)


def test_fmpy_simulate_ssp_flies_the_paper_flight(paper_flight):
    """simulate_ssp with the SSP's parameter set (the .ssv sets hold_until_measured =
    1): 60 s at a 1 ms macro step, reached, zero violations (T <= T_max, |tau| <=
    tau_max, alpha~ <= 35 deg, wall and sphere distances from p, cl.summary)."""
    rows = simulate_ssp_rows(60.0, 1e-3, ssp_parameter_set())
    assert len(rows) >= 60000
    s = cl.summary(rows, CONTROLLER)
    MEASURED["paper_flight_ssp_fmpy_simulate_ssp"] = s
    assert s["reached"] and s["violations"] == NO_VIOLATION, s
    assert 0.0 < s["min_obstacle_distance_m"] < 5.0, s  # the sphere was passed closely
    # the parameter set reached the FMUs: the first step (all-zero connectors) was
    # held (zero command, no active margin), every later one is a controller sample
    T, active = cl.col(rows, "T"), cl.col(rows, "active_constraint")
    assert T[0] == 0.0 and active[0] == 0 and np.all(active[1:] > 0)
    # the fmpy loop's flight up to the master's start: simulate_ssp steps both FMUs
    # from the previous values (Jacobi: one macro step of command delay, as libcosim,
    # < 1e-3 m alone) and its plant gets zero thrust for the first two steps (the
    # zero connector, then the held command): 2 ms of free fall, a 2 g h = 0.0196 m/s
    # downward kick that the position loop (kp = 1.0966, kd = 1.4661: wn = 1.05 rad/s)
    # answers with ~v0 / wn * e^-1 ~ 9 mm at ~1 s; the ERG carries a few mm of it
    # through the transit (measured: 8.9 mm max, 4.6 mm after 5 s) and both flights
    # settle at the same rest (1.9e-6 m after 40 s, 1.6e-12 m at 60 s).
    pos = [cl.COLUMNS.index(a) for a in ("p_x", "p_y", "p_z")]
    n = min(len(rows), len(paper_flight) - 1)  # row k of simulate_ssp: the state at (k+1) h
    diff = np.linalg.norm(rows[:n, pos] - paper_flight[1:n + 1, pos], axis=1)
    t = cl.col(rows, "t")[:n]
    MEASURED["max_position_difference_simulate_ssp_vs_fmpy_m"] = float(diff.max())
    assert diff.max() < 2e-2, diff.max()
    assert diff[t >= 40.0].max() < 1e-5 and diff[-1] < 1e-9, (diff[t >= 40.0].max(), diff[-1])


def test_ssp_in_libcosim_flies_the_paper_flight(paper_flight):
    rows = cosim.fly_libcosim_ssp(SSP, 60.0, 1e-3)
    s = cl.summary(rows, CONTROLLER)
    MEASURED["paper_flight_ssp_libcosim"] = s
    assert s["reached"] and s["violations"] == NO_VIOLATION, s
    pos = [cl.COLUMNS.index(a) for a in ("p_x", "p_y", "p_z")]
    diff = np.linalg.norm(rows[:, pos] - paper_flight[:, pos], axis=1)
    MEASURED["max_position_difference_ssp_libcosim_vs_fmpy_m"] = float(diff.max())
    assert diff.max() < 1e-3, diff.max()  # as test_libcosim.py: one macro step of delay


def test_osp_system_structure_in_libcosim_is_the_ssp_flight():
    """OspSystemStructure.xml (beside the FMI 2.0 FMUs) wires the same system: libcosim
    flies it exactly as it flies the SSP (same master, same parameters)."""
    a = cosim.fly_libcosim_osp(fmu_dir() / "OspSystemStructure.xml", 2.0, 1e-3)
    b = cosim.fly_libcosim_ssp(SSP, 2.0, 1e-3)
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[-1, 1:4]) > 0.5  # it flew (the goal is 80 m away)


# ------------------------------------------------------- hold_until_measured

ZERO_STATE = {a: 0.0 for a in cl.STATE}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_hold_until_measured_holds_on_the_all_zero_state_before_the_first_measurement(version):
    """hold_until_measured = 1: steps whose measured state is all zero (no
    measurement yet) hold the governor with a zero command; the first valid
    measurement then gets exactly the sample a fresh controller computes; after it,
    the all-zero state is an error again (a lost measurement, not a late start)."""
    c = cl.Fmu(PAIRS[version][0], "hold")
    fresh = cl.Fmu(PAIRS[version][0], "fresh")
    try:
        c.start({"hold_until_measured": 1})
        fresh.start()
        c.set(ZERO_STATE)
        for k in range(3):
            c.do_step(k * 1e-3, 1e-3)
            assert c.get(cl.OUTPUTS) == [0.0] * 4 + [0.0, 0.0, 0.0, 0.0] + [0.0] * 3
            assert c.get_ints([c.vr["active_constraint"]]) == [0]
        s = c.get_state()  # still waiting: a restored state waits too
        measured = dict(zip(cl.STATE, [0.0] * 6 + [1.0] + [0.0] * 6))  # the start state
        c.set(measured)
        c.do_step(3e-3, 1e-3)
        fresh.do_step(0.0, 1e-3)
        assert c.get(cl.OUTPUTS) == fresh.get(cl.OUTPUTS)  # the governor did not move
        assert c.get(["T"])[0] == pytest.approx(2.0 * 9.81)
        c.set(ZERO_STATE)
        with pytest.raises(Exception):
            c.do_step(4e-3, 1e-3)
        assert "non-zero quaternion" in c.log.errors()[-1]
        c.slave.reset()
        c.start({"hold_until_measured": 1})
        c.set(ZERO_STATE)
        c.do_step(0.0, 1e-3)  # a reset instance waits again
        c.set_state(s)
        c.do_step(3e-3, 1e-3)  # and so does a restored state taken while waiting
        assert c.get(["T"]) == [0.0]
        c.free_state(s)
    finally:
        c.close()
        fresh.close()


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("hold, inputs", [
    (0, ZERO_STATE),                          # strict default: q = 0 is an error
    (1, {**ZERO_STATE, "p_x": 1.0}),          # not all zero: an invalid measurement
    (1, {**ZERO_STATE, "omega_z": 1e-300}),
])
def test_zero_quaternion_is_an_error_unless_the_whole_state_is_zero_and_hold_is_on(
        version, hold, inputs):
    c = cl.Fmu(PAIRS[version][0], "strict")
    try:
        c.start({"hold_until_measured": hold})
        c.set(inputs)
        with pytest.raises(Exception):
            c.do_step(0.0, 1e-3)
        assert "attitude input (q_w, q_x, q_y, q_z) has norm 0" in c.log.errors()[-1]
    finally:
        c.close()


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_hold_until_measured_is_0_or_1(version):
    c = cl.Fmu(PAIRS[version][0], "range")
    try:
        with pytest.raises(cl.FmuError) as e:
            c.start({"hold_until_measured": 2})
        assert "`hold_until_measured` = 2: must lie in [0, 1]" in " ".join(e.value.messages)
    finally:
        c.close()
