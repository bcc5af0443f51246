"""A flight from Python is bit-identical to `uav-erg fly` (ideal plant, paper scenario):
every trajectory column, the summary and the design report."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
import uav_erg

from conftest import PAPER, run_cli

# summary.json keys that measure the run's wall clock, not the flight
WALL_CLOCK_KEYS = {"wall_clock_s", "real_time_factor"}


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [[float(v) for v in line.split(",")] for line in f]
    return header, np.array(rows, dtype=np.float64)


@pytest.fixture(scope="module")
def cli_flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli-fly")
    run_cli("fly", PAPER, "--out", out, "--no-figures")
    import json

    header, data = read_csv(out / "trajectory.csv")
    summary = json.loads((out / "summary.json").read_text())
    design = json.loads((out / "design.json").read_text())
    return header, data, summary, design


@pytest.fixture(scope="module")
def py_flight():
    return uav_erg.fly(uav_erg.Scenario.from_file(PAPER), plant="ideal")


def test_columns_are_the_clis(cli_flight, py_flight):
    header, _, _, _ = cli_flight
    assert py_flight["columns"] == header
    assert uav_erg.trajectory_columns() == header
    assert list(py_flight["trajectory"]) == header
    # SPEC section 8 columns first
    assert header[:4] == ["t", "p_x", "p_y", "p_z"] and header[30] == "obstacle_dist_min"


def test_trajectory_bit_identical(cli_flight, py_flight):
    _, data, _, _ = cli_flight
    arr = py_flight["data"]
    assert arr.dtype == np.float64 and arr.shape == data.shape == (60001, 39)
    # the CSV's numbers are Rust's shortest round-trip text: float() gives the f64 back
    mismatch = np.argwhere(arr.view(np.uint64) != data.view(np.uint64))
    assert mismatch.size == 0, f"first differing (row, column): {mismatch[:5].tolist()}"
    for i, c in enumerate(py_flight["columns"]):
        assert np.array_equal(py_flight["trajectory"][c].view(np.uint64), data[:, i].view(np.uint64)), c


def test_summary_and_design_identical(cli_flight, py_flight):
    _, _, summary, design = cli_flight
    s = dict(py_flight["summary"])
    assert set(s) == set(summary)
    for k in WALL_CLOCK_KEYS:
        s.pop(k)
        summary = {kk: v for kk, v in summary.items() if kk != k}
    assert s == summary
    assert s["reached"] and s["violations"] == {"thrust": 0, "torque": 0, "wall": 0, "obstacle": 0, "attitude": 0}
    assert py_flight["design"] == design
    assert uav_erg.Design(uav_erg.Scenario.from_file(PAPER)).report == design


def test_rapier_plant_runs():
    """plant="rapier" reaches the harness's rapier plant (a short flight)."""
    d = uav_erg.Scenario.paper().to_dict()
    d["duration_s"] = 1.0
    f = uav_erg.fly(uav_erg.Scenario.from_dict(d), plant="rapier")
    assert f["summary"]["plant"] == "rapier" and f["data"].shape == (1001, 39)
    assert "rapier" in uav_erg.plant_names() and "ideal" in uav_erg.plant_names()


def test_quadrotor_plant_runs_and_returns_its_rotors():
    """plant="quadrotor" flies the motor-level quadrotor (a short flight); `rotors` holds
    rotors.csv's columns, whose demanded wrench is the controller's (T, tau) bit for bit."""
    d = uav_erg.Scenario.paper().to_dict()
    d["duration_s"] = 1.0
    f = uav_erg.fly(uav_erg.Scenario.from_dict(d), plant="quadrotor")
    s = f["summary"]
    assert s["plant"] == "quadrotor" and s["rotor_saturated_samples"] == 0
    assert 0.7 < s["max_rotor_command_ratio"] < 1.0
    r, t = f["rotors"], f["trajectory"]
    assert len(r["t"]) == len(t["t"]) - 1  # the last sample is not applied
    for a, b in [("T_demanded", "T"), ("tau_x_demanded", "tau_x"), ("tau_y_demanded", "tau_y")]:
        assert np.array_equal(r[a], t[b][:-1]), a
    w = np.stack([r[f"w_{i}"] for i in range(1, 5)])
    assert ((100.0 <= w) & (w <= 800.0)).all()
    assert uav_erg.fly(uav_erg.Scenario.from_dict(d), plant="ideal")["rotors"] is None


def test_dict_round_trip():
    s = uav_erg.Scenario.from_file(PAPER)
    d = s.to_dict()
    assert uav_erg.Scenario.from_dict(d).to_dict() == d
    assert d["name"] == "paper" and d["limits"]["T_max"] == 39.24


def test_gil_released_during_flight():
    """Another Python thread keeps running while a flight is in Rust."""
    s = uav_erg.Scenario.paper()
    done = threading.Event()
    ticks_during = []

    def fly():
        uav_erg.fly(s, plant="rapier", record=False)  # the rapier plant: ~0.2-0.6 s of Rust
        done.set()

    t = threading.Thread(target=fly)
    t0 = time.perf_counter()
    t.start()
    n = 0
    while not done.is_set():
        n += 1
        time.sleep(0.001)
    t.join()
    ticks_during.append(n)
    elapsed = time.perf_counter() - t0
    # a held GIL would leave this loop at a tick or two however long the flight; with
    # it released the loop ticks about once a millisecond (the ideal plant's flight,
    # ~40 ms on an idle machine, was too short to tell)
    assert n > 20, (elapsed, n)


DIGESTS = Path(__file__).resolve().parent / "data" / "digests.txt"


def test_outputs_are_byte_equal_to_the_recorded_ones(py_flight):
    """The package's flights (paper on the ideal and the quadrotor plant: every sample,
    the rotors, the summary without its wall-clock keys) against
    python/tests/data/digests.txt, byte for byte (issue 19: a refactor leaves them equal;
    a change that means to alter them re-records with UAV_ERG_BLESS=1 and says why)."""
    import hashlib
    import json
    import os

    quad = uav_erg.fly(uav_erg.Scenario.from_file(PAPER), plant="quadrotor")
    rotors = np.stack([np.asarray(v, dtype=np.float64) for v in quad["rotors"].values()])

    def summary(f):
        s = {k: v for k, v in f["summary"].items() if k not in WALL_CLOCK_KEYS}
        return json.dumps(s, sort_keys=True).encode()

    now = {
        "paper ideal data": py_flight["data"].tobytes(),
        "paper ideal summary": summary(py_flight),
        "paper quadrotor data": quad["data"].tobytes(),
        "paper quadrotor rotors": np.ascontiguousarray(rotors).tobytes(),
        "paper quadrotor summary": summary(quad),
    }
    now = {k: hashlib.sha256(v).hexdigest() for k, v in now.items()}
    if os.environ.get("UAV_ERG_BLESS"):
        DIGESTS.parent.mkdir(exist_ok=True)
        DIGESTS.write_text("# sha256 of the package's outputs (python/tests/test_flight.py); "
                           "bless with UAV_ERG_BLESS=1\n"
                           + "".join(f"{k} {v}\n" for k, v in sorted(now.items())))
        return
    recorded = dict(line.rsplit(" ", 1) for line in DIGESTS.read_text().splitlines()
                    if line.strip() and not line.startswith("#"))
    differ = sorted(k for k in now if recorded.get(k) != now[k])
    assert not differ and set(recorded) == set(now), f"differ from {DIGESTS}: {differ}"
