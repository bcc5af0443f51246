"""FMU state: get/set and serialize/deserialize replay a flight exactly."""

import shutil

import numpy as np
import pytest
from conftest import CONTROLLER, PAIRS
from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu

import closed_loop as cl


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_get_set_and_serialized_state_replay_the_same_10_s(version):
    CONTROLLER, PLANT = PAIRS[version]
    sim = cl.CoSimulation(CONTROLLER, PLANT, name="a")
    try:
        sim.run(10.0)
        saved = sim.get_state()
        blobs = (sim.controller.serialize_state(saved[0]),
                 sim.plant.serialize_state(saved[1]))
        first = sim.run(10.0)
        # fmi2SetFMUstate
        sim.set_state(saved)
        again = sim.run(10.0)
        # fmi2DeSerializeFMUstate into the same instances
        restored = (sim.controller.deserialize_state(blobs[0]),
                    sim.plant.deserialize_state(blobs[1]), saved[2], saved[3])
        sim.set_state(restored)
        from_bytes = sim.run(10.0)
        sim.free_state(restored)
        sim.free_state(saved)
    finally:
        sim.close()
    # ... and into fresh instances (a new co-simulation, defaults: same parameters)
    other = cl.CoSimulation(CONTROLLER, PLANT, name="b")
    try:
        other.set_state((other.controller.deserialize_state(blobs[0]),
                         other.plant.deserialize_state(blobs[1]), saved[2], saved[3]))
        fresh = other.run(10.0)
    finally:
        other.close()
    assert first.shape == (10000, len(cl.COLUMNS))
    assert first[0, 0] == 10.0 and np.ptp(cl.col(first, "p_y")) > 1.0  # it did fly
    assert np.array_equal(first, again)
    assert np.array_equal(first, from_bytes)
    assert np.array_equal(first, fresh)


def test_serialized_state_through_simulate_fmu():
    """fmpy's own path: leg 1 without a stop time (fmpy's state would carry it), then
    the same leg twice from the serialized state."""
    md = read_model_description(str(CONTROLLER))
    unzipdir = extract(str(CONTROLLER))
    fmu = instantiate_fmu(unzipdir, md)
    try:
        # a measured position creeping along y (interpolated by fmpy), so outputs vary
        creep = np.array([(0.0, 0.0), (2.0, 0.1)], dtype=[("time", float), ("p_y", float)])
        kw = dict(model_description=md, fmu_instance=fmu, output_interval=1e-3, input=creep,
                  output=["T", "tau_x", "w_y", "theta", "delta_w"])
        simulate_fmu(unzipdir, stop_time=1.0, terminate=False, set_stop_time=False, **kw)
        state = fmu.serializeFMUstate(fmu.getFMUstate())
        a = simulate_fmu(unzipdir, start_time=1.0, stop_time=2.0, initialize=False,
                         terminate=False, **kw)
        b = simulate_fmu(unzipdir, start_time=1.0, stop_time=2.0, initialize=False,
                         terminate=False, fmu_state=state, **kw)
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    assert len(a) == len(b) > 900
    for n in a.dtype.names:
        assert np.array_equal(a[n], b[n]), n
    assert np.ptp(a["T"]) > 0 and np.ptp(a["tau_x"]) > 0
