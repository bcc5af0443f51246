"""Shared fixtures of the FMU tests (fmpy): FMU paths, the Rust reference run and
the paper flight through both FMUs (once per session), and small helpers.

The FMUs are looked up in $UAV_ERG_FMU_DIR, else <cargo target dir>/fmu (the
target dir from $CARGO_TARGET_DIR, else `cargo metadata`), as scripts/build-fmu.sh
writes them; the Rust tool uav-erg-fmu in <target dir>/release.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "fmu" / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import closed_loop as cl  # noqa: E402


@lru_cache(maxsize=1)
def target_dir() -> Path:
    if os.environ.get("CARGO_TARGET_DIR"):
        return Path(os.environ["CARGO_TARGET_DIR"])
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--locked"],
        cwd=REPO, check=True, capture_output=True, text=True,
    ).stdout
    return Path(json.loads(meta)["target_directory"])


def fmu_dir() -> Path:
    d = os.environ.get("UAV_ERG_FMU_DIR")
    return Path(d) if d else target_dir() / "fmu"


CONTROLLER = fmu_dir() / "uav_erg_controller.fmu"
PLANT = fmu_dir() / "uav_plant.fmu"
#: the FMI 3.0 builds of the same models (scripts/build-fmu.sh writes both)
CONTROLLER3 = fmu_dir() / "fmi3" / "uav_erg_controller.fmu"
PLANT3 = fmu_dir() / "fmi3" / "uav_plant.fmu"
#: (controller, plant) per FMI version, for parametrized tests
PAIRS = {"fmi2": (CONTROLLER, PLANT), "fmi3": (CONTROLLER3, PLANT3)}
TOOL = target_dir() / "release" / "uav-erg-fmu"
#: measured figures of this run, for the README/notes (written at session end)
MEASURED: dict = {}


def pytest_sessionstart(session):
    missing = [p for p in (CONTROLLER, PLANT, CONTROLLER3, PLANT3, TOOL) if not p.exists()]
    if missing:
        raise pytest.UsageError(
            f"missing {', '.join(map(str, missing))}: run scripts/build-fmu.sh first"
        )


def pytest_sessionfinish(session, exitstatus):
    if MEASURED:
        out = fmu_dir() / "test-measurements.json"
        out.write_text(json.dumps(MEASURED, indent=2) + "\n")


@pytest.fixture(scope="session")
def controller_fmu() -> Path:
    return CONTROLLER


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return PLANT


@pytest.fixture(scope="session")
def paper_flight() -> np.ndarray:
    """The paper scenario through both FMUs: 60 s, communication step 1 ms."""
    return cl.fly(CONTROLLER, PLANT, 60.0, 1e-3)


@pytest.fixture(scope="session")
def paper_flight3() -> np.ndarray:
    """The paper scenario through the FMI 3.0 pair: 60 s, communication step 1 ms."""
    return cl.fly(CONTROLLER3, PLANT3, 60.0, 1e-3)


@pytest.fixture(scope="session")
def reference_flight(tmp_path_factory) -> tuple[dict, str]:
    """The Rust ideal-plant run of the same scenario (uav_erg::sim::fly, 1 ms)."""
    out = tmp_path_factory.mktemp("reference") / "reference.csv"
    r = subprocess.run([str(TOOL), "reference", str(out), "60"], check=True,
                       capture_output=True, text=True)
    with open(out) as f:
        names = f.readline().strip().split(",")
    table = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return {n: table[:, i] for i, n in enumerate(names)}, r.stdout


@lru_cache(maxsize=None)
def baseline(duration: float, version: str = "fmi2") -> np.ndarray:
    """The default closed loop of the FMI `version` pair for `duration` s (cached)."""
    return cl.fly(*PAIRS[version], duration)


def controller_samples(params=None, init_inputs=None, step_inputs=None, n=1, step=1e-3,
                       log=None, categories=None, version="fmi2") -> list[dict]:
    """The controller alone (FMI `version`): initialize with `init_inputs` (default:
    the paper's start), then set `step_inputs` and run `n` steps of `step` with the
    inputs held; the outputs after each step."""
    log = log if log is not None else cl.Log()
    c = cl.Fmu(PAIRS[version][0], "open-loop", log, logging_on=bool(categories))
    try:
        if categories:
            c.slave.setDebugLogging(True, categories)
        c.start(params, init_inputs)
        if step_inputs:
            c.set(step_inputs)
        rows = []
        vr_active = [c.vr["active_constraint"]]
        for k in range(n):
            c.do_step(k * step, step)
            out = dict(zip(cl.OUTPUTS, c.get(cl.OUTPUTS)))
            out["active_constraint"] = c.get_ints(vr_active)[0]
            rows.append(out)
        return rows
    finally:
        c.close()


def run_case(name: str, timeout: float = 60.0, version: str = "fmi2") -> dict:
    """Run `cases.py NAME` on the FMI `version` pair in a fresh interpreter (a crash
    fails the test, it does not kill pytest); return its JSON report."""
    controller, plant = PAIRS[version]
    r = subprocess.run(
        [sys.executable, str(Path(__file__).with_name("cases.py")), name,
         str(controller), str(plant)],
        capture_output=True, text=True, timeout=timeout,
    )
    assert r.returncode == 0, (
        f"case {name}: exit code {r.returncode} (negative = killed by signal)\n"
        f"stdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    )
    return json.loads(r.stdout.strip().splitlines()[-1])
