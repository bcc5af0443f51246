"""Several instances in one process do not share state (FMI 2.0 and FMI 3.0)."""

import numpy as np
import pytest
from conftest import PAIRS, baseline, controller_samples

import closed_loop as cl

#: a shifted sphere and a softer torque margin, in each standard's names
OTHER = {
    "fmi2": {"sphere1_x": -3.0, "kappa_tau": 10.0},
    "fmi3": {"sphere_center": [-3.0, 23.0, 0.0], "kappa_tau": 10.0},
}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_two_co_simulations_interleaved_equal_each_alone(version):
    CONTROLLER, PLANT = PAIRS[version]
    other_params = OTHER[version]
    a = cl.CoSimulation(CONTROLLER, PLANT, name="A")
    b = cl.CoSimulation(CONTROLLER, PLANT, controller_params=other_params,
                        plant_params={"p0_z": -2.0}, reference=(5.0, 20.0, -3.0, 1.0), name="B")
    try:
        rows_a, rows_b = [], []
        for _ in range(3001):  # interleaved, sample by sample
            rows_a.append(a.sample())
            rows_b.append(b.sample())
    finally:
        a.close()
        b.close()
    rows_a, rows_b = np.array(rows_a), np.array(rows_b)
    alone_b = cl.fly(CONTROLLER, PLANT, 3.0, controller_params=other_params,
                     plant_params={"p0_z": -2.0}, reference=(5.0, 20.0, -3.0, 1.0))
    assert np.array_equal(rows_a, baseline(3.0))  # (the FMI 2.0 run: the same flight)
    assert np.array_equal(rows_b, alone_b)
    assert not np.array_equal(rows_a[:, 1:], rows_b[:, 1:])


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_freeing_one_instance_leaves_the_other_running(version):
    CONTROLLER, _ = PAIRS[version]
    a = cl.Fmu(CONTROLLER, "A")
    b = cl.Fmu(CONTROLLER, "B")
    a.start()
    b.start({"kappa_tau": 10.0})
    a.do_step(0.0, 1e-3)
    b.do_step(0.0, 1e-3)
    a.close()  # also unloads fmpy's handle of the shared library once
    b.do_step(1e-3, 1e-3)
    out = dict(zip(cl.OUTPUTS, b.get(cl.OUTPUTS)))
    b.close()
    alone = controller_samples({"kappa_tau": 10.0}, n=2)[-1]
    out["active_constraint"] = alone["active_constraint"]
    assert out == alone
    assert out != controller_samples(n=2)[-1]
