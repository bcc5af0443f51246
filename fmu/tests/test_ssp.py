"""The SSP system file target/fmu/uav_erg_closed_loop.ssp in fmpy and in libcosim."""

import shutil

import numpy as np
import pytest
from conftest import CONTROLLER, MEASURED, fmu_dir

import closed_loop as cl
import cosim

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
    # the paper scenario: every parameter at the table's start value
    assert params["controller"] == {k: v for k, v in cl.start_values(CONTROLLER).items()
                                    if k in params["controller"]}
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


def test_fmpy_simulate_ssp_feeds_zero_connectors_to_the_first_step():
    """fmpy 0.3.32's own SSP master (`fmpy.ssp.simulation.simulate_ssp`) sets every
    connector to 0.0 and steps every component before it applies any connection, so
    the controller's first doStep sees the attitude q = 0, which it rejects (a zero
    quaternion is an invalid measurement). This test pins that limitation: if fmpy
    changes, it fails and the SSP flight above should move to simulate_ssp."""
    from fmpy.ssp.simulation import simulate_ssp

    with pytest.raises(Exception, match="fmi2DoStep failed"):
        simulate_ssp(str(SSP), stop_time=0.002, step_size=1e-3)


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
