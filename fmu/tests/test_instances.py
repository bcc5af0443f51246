"""Several instances in one process do not share state."""

import numpy as np
from conftest import CONTROLLER, PLANT, baseline, controller_samples

import closed_loop as cl


def test_two_co_simulations_interleaved_equal_each_alone():
    other_params = {"sphere1_x": -3.0, "kappa_tau": 10.0}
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
    assert np.array_equal(rows_a, baseline(3.0))
    assert np.array_equal(rows_b, alone_b)
    assert not np.array_equal(rows_a[:, 1:], rows_b[:, 1:])


def test_freeing_one_instance_leaves_the_other_running():
    a = cl.Fmu(CONTROLLER, "A")
    b = cl.Fmu(CONTROLLER, "B")
    a.start()
    b.start({"kappa_tau": 10.0})
    a.slave.doStep(0.0, 1e-3)
    b.slave.doStep(0.0, 1e-3)
    a.close()  # also unloads fmpy's handle of the shared library once
    b.slave.doStep(1e-3, 1e-3)
    out = dict(zip(cl.OUTPUTS, b.get(cl.OUTPUTS)))
    b.close()
    alone = controller_samples({"kappa_tau": 10.0}, n=2)[-1]
    out["active_constraint"] = alone["active_constraint"]
    assert out == alone
    assert out != controller_samples(n=2)[-1]
