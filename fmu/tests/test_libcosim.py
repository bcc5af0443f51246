"""The second importer: DNV's libcosim (libcosimpy) flies the FMI 2.0 pair."""

import time

import numpy as np
from conftest import CONTROLLER, MEASURED, PLANT

import closed_loop as cl
import cosim

NO_VIOLATION = {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}
#: libcosim's fixed-step master hands the controller's command to the plant one macro
#: step later than the fmpy loop (Jacobi vs Gauss-Seidel, see cosim.py): at 1 ms and
#: speeds below ~4 m/s that shifts the path by well under a millimetre (measured
#: 1.4e-4 m at 1 ms); 1e-3 m still fails on any real wiring or model difference.
LIBCOSIM_VS_FMPY_M = 1e-3


def test_libcosim_paper_flight_at_1_ms_reaches_with_no_violation_and_agrees_with_fmpy(paper_flight):
    t0 = time.perf_counter()
    rows = cosim.fly_libcosim(CONTROLLER, PLANT, 60.0, 1e-3)
    MEASURED["libcosim_paper_flight_wall_s"] = time.perf_counter() - t0
    s = cl.summary(rows, CONTROLLER)
    MEASURED["paper_flight_libcosim"] = s
    assert s["reached"], s
    assert s["violations"] == NO_VIOLATION, s
    assert rows.shape == paper_flight.shape
    pos = [cl.COLUMNS.index(a) for a in ("p_x", "p_y", "p_z")]
    diff = np.linalg.norm(rows[:, pos] - paper_flight[:, pos], axis=1)
    MEASURED["max_position_difference_libcosim_vs_fmpy_m"] = float(diff.max())
    assert diff.max() < LIBCOSIM_VS_FMPY_M, diff.max()
    # the delay is real: the two masters are not the same computation
    assert diff.max() > 0.0
