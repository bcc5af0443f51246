"""The paper flight through the two FMUs (controller + ERG, ideal plant) in fmpy."""

import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import CONTROLLER, MEASURED, PAIRS, PLANT, REPO, baseline, controller_samples

import closed_loop as cl

R_STAR = np.array([0.0, 80.0, 0.0])  # r* = r: the goal is admissible (SPEC section 6)


def positions(rows):
    return np.column_stack([cl.col(rows, a) for a in ("p_x", "p_y", "p_z")])


def flight_of(version, request):
    """The session's paper flight through the FMI `version` pair (conftest fixtures)."""
    return request.getfixturevalue({"fmi2": "paper_flight", "fmi3": "paper_flight3"}[version])


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_paper_flight_reaches_r_star_with_no_constraint_violated(version, request):
    paper_flight = flight_of(version, request)
    s = cl.summary(paper_flight, PAIRS[version][0])
    MEASURED[{"fmi2": "paper_flight_fmu", "fmi3": "paper_flight_fmu3"}[version]] = s
    assert np.linalg.norm(np.array(s["final_position"]) - R_STAR) < 0.1, s
    assert s["final_speed"] < 0.1, s
    assert s["reached"], s
    assert s["violations"] == {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}
    # the constraints were not trivially far: the sphere was passed closely
    assert 0.0 < s["min_obstacle_distance_m"] < 5.0, s
    # thrust, torque and attitude error stayed inside their limits (SPEC section 9 defaults)
    assert s["max_thrust_N"] <= 39.24 and s["max_torque_Nm"] <= 0.2
    assert s["max_attitude_error_deg"] <= 35.0


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_paper_flight_matches_the_rust_ideal_plant_run(version, request, reference_flight):
    paper_flight = flight_of(version, request)
    suffix = "" if version == "fmi2" else "_fmi3"
    ref, stdout = reference_flight
    assert "reached=true" in stdout, stdout
    assert len(ref["t"]) == len(paper_flight) == 60001
    np.testing.assert_allclose(cl.col(paper_flight, "t"), ref["t"], rtol=0, atol=1e-9)
    p_ref = np.column_stack([ref[a] for a in ("p_x", "p_y", "p_z")])
    diff = np.linalg.norm(positions(paper_flight) - p_ref, axis=1)
    MEASURED["max_position_difference_fmu_vs_rust_m" + suffix] = float(diff.max())
    assert diff.max() < 1e-3, f"max position difference {diff.max()} m at t = {ref['t'][diff.argmax()]}"
    # the commands and the applied reference agree as closely
    for a in ("T", "tau_x", "tau_y", "tau_z", "w_x", "w_y", "w_z", "theta"):
        assert np.max(np.abs(cl.col(paper_flight, a) - ref[a])) < 1e-6, a
    assert np.array_equal(cl.col(paper_flight, "active_constraint"), ref["active_constraint"])
    # the same time to goal as the Rust summary (which also checks the yaw)
    rust_ttg = float(re.search(r"time_to_goal_s=Some\(([0-9.]+)\)", stdout).group(1))
    fmu_ttg = cl.summary(paper_flight, PAIRS[version][0])["time_to_goal_s"]
    MEASURED["time_to_goal_s" + suffix] = {"fmu": fmu_ttg, "rust": rust_ttg}
    assert abs(fmu_ttg - rust_ttg) < 1.5e-3


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_example_script_writes_csv_and_png(tmp_path, version):
    controller, plant = PAIRS[version]
    r = subprocess.run(
        [sys.executable, str(REPO / "fmu" / "examples" / "closed_loop.py"),
         "--controller", str(controller), "--plant", str(plant),
         "--out", str(tmp_path), "--duration", "2"],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    lines = (tmp_path / "closed_loop.csv").read_text().splitlines()
    assert lines[0].split(",") == cl.COLUMNS
    assert len(lines) == 1 + 2001
    assert (tmp_path / "closed_loop.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "violations: {'thrust': 0" in r.stdout


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_variable_communication_steps_equal_the_same_samples_in_one_step(version):
    """ZOH at erg_step inside doStep: one doStep of 7 ms runs the samples at 0..6 ms
    with the inputs held, exactly as seven 1 ms steps do."""
    held = {"p_x": 0.3, "v_y": -0.2, "omega_z": 0.01}
    seven = controller_samples(step_inputs=held, n=7, step=1e-3, version=version)[-1]
    one = controller_samples(step_inputs=held, n=1, step=7e-3, version=version)[-1]
    assert one == seven
    # a step shorter than erg_step that contains no sample leaves the outputs unchanged
    c = cl.Fmu(PAIRS[version][0], "short-steps")
    try:
        c.start()
        vr = c.refs(cl.OUTPUTS)
        c.do_step(0.0, 1e-3)          # sample at 0
        a = c.get_reals(vr)
        c.do_step(1e-3, 0.4e-3)       # sample at 1 ms
        b = c.get_reals(vr)
        c.do_step(1.4e-3, 0.4e-3)     # [1.4, 1.8) ms: no sample
        c2 = c.get_reals(vr)
        c.do_step(1.8e-3, 0.4e-3)     # sample at 2 ms
        d = c.get_reals(vr)
    finally:
        c.close()
    assert a != b and b == c2 and c2 != d


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_plant_variable_step_is_rk4_substeps(version):
    """One plant doStep of 10 ms = ten 1 ms steps with the same held input."""
    def run(steps):
        p = cl.Fmu(PAIRS[version][1], "plant-steps")
        try:
            p.start({"q0_w": 1.0}, {"T": 15.0, "tau_x": 0.01})
            t = 0.0
            for h in steps:
                p.do_step(t, h)
                t += h
            return np.array(p.get(cl.STATE))
        finally:
            p.close()
    np.testing.assert_allclose(run([0.01]), run([0.001] * 10), rtol=0, atol=1e-12)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_fmpy_simulate_fmu_runs_both_fmus(version):
    """The importer's default path (fmpy.simulate_fmu) loads and runs both FMUs."""
    from fmpy import simulate_fmu

    controller, plant = PAIRS[version]
    res = simulate_fmu(str(controller), stop_time=1.0, output_interval=1e-3,
                       output=["T", "w_y", "active_constraint"])
    assert len(res) == 1001 and res["w_y"][-1] > 0.0  # w moves towards r
    inp = np.array([(0.0, 0.0)], dtype=[("time", float), ("T", float)])  # free fall
    res = simulate_fmu(str(plant), stop_time=1.0, output_interval=1e-3, input=inp,
                       output=["p_z"])
    np.testing.assert_allclose(res["p_z"][-1], 9.81 / 2, rtol=1e-9)
    assert baseline(1.0, version).shape == (1001, len(cl.COLUMNS))


DIGESTS = REPO / "fmu" / "tests" / "data" / "digests.txt"


def _recorded(path):
    """The recorded sha256 per key of a digests file (absent: empty)."""
    if not path.exists():
        return {}
    rows = (line.rsplit(" ", 1) for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#"))
    return {k: v for k, v in rows}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_paper_flight_is_byte_equal_to_the_recorded_one(version, request):
    """The fmpy flight's every sample, byte for byte, against fmu/tests/data/digests.txt
    (issue 19: a refactor leaves it equal; a change that means to alter the flight
    re-records it with UAV_ERG_BLESS=1 and says why)."""
    import hashlib
    import os

    flight = flight_of(version, request)
    key = f"fmpy paper {version}"
    digest = hashlib.sha256(np.ascontiguousarray(flight).tobytes()).hexdigest()
    recorded = _recorded(DIGESTS)
    if os.environ.get("UAV_ERG_BLESS"):
        recorded[key] = digest
        DIGESTS.write_text("# sha256 of the fmpy flights (fmu/tests/test_closed_loop.py); "
                           "bless with UAV_ERG_BLESS=1\n"
                           + "".join(f"{k} {v}\n" for k, v in sorted(recorded.items())))
        return
    assert recorded.get(key) == digest, f"{key}: {digest} != recorded {recorded.get(key)}"
