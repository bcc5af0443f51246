#!/usr/bin/env python3
"""Fly the paper scenario through the two FMUs with fmpy: controller + ERG FMU
(uav_erg_controller.fmu) and ideal plant FMU (uav_plant.fmu) in a Python
co-simulation loop; write closed_loop.csv and closed_loop.png.

    python fmu/examples/closed_loop.py                      # FMUs from target/fmu
    python fmu/examples/closed_loop.py --controller X.fmu --plant Y.fmu --out DIR

Copy this file to start your own loop. At each communication point t (step h):

    1. set the controller's state inputs to the plant's outputs at t,
    2. controller.doStep(t, h): it samples at t (every erg_step, zero-order hold)
       and its outputs T, tau are the command for [t, t + h),
    3. set the plant's inputs T, tau and plant.doStep(t, h): plant outputs at t + h.

Needs: fmpy, numpy, matplotlib (see fmu/requirements-test.txt for tested versions).
"""

from __future__ import annotations

import argparse
import atexit
import csv
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

REPO = Path(__file__).resolve().parents[2]

#: The measured state: the plant's outputs and the controller's first inputs.
STATE = [
    "p_x", "p_y", "p_z", "v_x", "v_y", "v_z",
    "q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z",
]
REFERENCE = ["r_x", "r_y", "r_z", "phi"]
COMMAND = ["T", "tau_x", "tau_y", "tau_z"]
#: The controller's Real outputs.
OUTPUTS = COMMAND + ["w_x", "w_y", "w_z", "theta", "delta_w", "delta_theta", "alpha_err_deg"]
#: The CSV columns, one row per communication point.
COLUMNS = ["t"] + STATE + REFERENCE + OUTPUTS + ["active_constraint"]

#: The paper's guidance reference: r = (0, 80, 0), phi = pi (SPEC section 6).
PAPER_REFERENCE = (0.0, 80.0, 0.0, math.pi)

LEVELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


def default_fmu_dir() -> Path:
    """Where scripts/build-fmu.sh puts the FMUs: <cargo target dir>/fmu."""
    target = os.environ.get("CARGO_TARGET_DIR")
    return Path(target) / "fmu" if target else REPO / "target" / "fmu"


class Log:
    """Collects the FMUs' log messages (and prints them if `echo`)."""

    def __init__(self, echo: bool = False):
        self.echo = echo
        self.messages: list[tuple[str, str, str, str]] = []  # (instance, status, category, text)
        self._keep = []

    def callbacks(self) -> fmi2CallbackFunctions:
        def logger(env, instance, status, category, message):
            # The FMUs pass the message pre-formatted, with '%' escaped as '%%'.
            text = (message or b"").decode("utf-8", "replace").replace("%%", "%")
            entry = ((instance or b"").decode(), LEVELS[status], (category or b"").decode(), text)
            self.messages.append(entry)
            if self.echo:
                print(f"[{entry[1]}] {entry[0]} {entry[2]}: {text}", file=sys.stderr)

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        # allocateMemory/freeMemory stay NULL: the FMUs use their own allocator
        self._keep.append(cb.logger)  # keep the ctypes callbacks alive
        return cb

    def fmi3_logger(self, instance: str):
        """The `logMessage` callback of fmpy's FMU3Slave.instantiate (FMI 3.0 passes
        the plain message, no instance name: `instance` names it here)."""

        def logger(env, status, category, message):
            text = (message or b"").decode("utf-8", "replace")
            entry = (instance, LEVELS[status], (category or b"").decode(), text)
            self.messages.append(entry)
            if self.echo:
                print(f"[{entry[1]}] {entry[0]} {entry[2]}: {text}", file=sys.stderr)

        return logger

    def errors(self) -> list[str]:
        return [m[3] for m in self.messages if m[1] in ("ERROR", "FATAL")]

    def warnings(self) -> list[str]:
        return [m[3] for m in self.messages if m[1] == "WARNING"]


class FmuError(Exception):
    """An FMI call failed: fmpy's exception plus the FMU's error messages."""

    def __init__(self, cause, messages):
        super().__init__(f"{cause}: {' | '.join(messages) or '(no log message)'}")
        self.status = getattr(cause, "status", None)
        self.messages = messages


_extracted: dict[tuple[str, float], str] = {}


class Fmu:
    """One instance of an FMU: fmpy's FMU2Slave or FMU3Slave (by the FMU's
    fmiVersion) plus value references by name, and the calls of both standards under
    one name (`get`, `set`, `get_reals`, `set_reals`, `get_ints`, `do_step`)."""

    def __init__(self, path: str | Path, name: str, log: Log | None = None,
                 logging_on: bool = False):
        path = str(path)
        key = (os.path.abspath(path), os.path.getmtime(path))
        if key not in _extracted:
            _extracted[key] = extract(path)
            atexit.register(shutil.rmtree, _extracted[key], True)
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.causality = {v.name: v.causality for v in self.md.modelVariables}
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.log = log if log is not None else Log()
        if self.fmi3:
            self.slave = FMU3Slave(
                guid=self.md.guid,
                unzipDirectory=_extracted[key],
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=name,
            )
            self.slave.instantiate(loggingOn=logging_on, logMessage=self.log.fmi3_logger(name))
        else:
            self.slave = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=_extracted[key],
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=name,
            )
            self.slave.instantiate(callbacks=self.log.callbacks(), loggingOn=logging_on)

    def refs(self, names):
        return [self.vr[n] for n in names]

    def set(self, values: dict):
        """Set Real/Float64 (scalars or, FMI 3.0, arrays as flat sequences) and
        Integer/Int32/UInt64 variables by name."""
        reals = {k: v for k, v in values.items() if self.types[k] in ("Real", "Float64")}
        ints = {k: v for k, v in values.items() if self.types[k] in ("Integer", "Int32")}
        uints = {k: v for k, v in values.items() if self.types[k] == "UInt64"}
        unknown = set(values) - set(reals) - set(ints) - set(uints)
        if unknown:
            raise KeyError(f"not Real, Integer or UInt64 variables: {sorted(unknown)}")
        if reals:
            flat = [float(x) for v in reals.values() for x in np.ravel(v)]
            self.set_reals(self.refs(reals), flat)
        if ints:
            if self.fmi3:
                self.slave.setInt32(self.refs(ints), [int(v) for v in ints.values()])
            else:
                self.slave.setInteger(self.refs(ints), [int(v) for v in ints.values()])
        if uints:
            self.slave.setUInt64(self.refs(uints), [int(v) for v in uints.values()])

    def get(self, names) -> list:
        return self.get_reals(self.refs(names))

    def get_reals(self, vrs, n=None) -> list:
        return self.slave.getFloat64(vrs, n) if self.fmi3 else self.slave.getReal(vrs)

    def set_reals(self, vrs, values):
        if self.fmi3:
            self.slave.setFloat64(vrs, values)
        else:
            self.slave.setReal(vrs, values)

    def get_ints(self, vrs) -> list:
        return self.slave.getInt32(vrs) if self.fmi3 else self.slave.getInteger(vrs)

    def do_step(self, t: float, h: float):
        self.slave.doStep(t, h)

    # FMU state (fmpy spells the FMI 2.0 and 3.0 calls differently)
    def get_state(self):
        return self.slave.getFMUState() if self.fmi3 else self.slave.getFMUstate()

    def set_state(self, s):
        return self.slave.setFMUState(s) if self.fmi3 else self.slave.setFMUstate(s)

    def free_state(self, s):
        return self.slave.freeFMUState(s) if self.fmi3 else self.slave.freeFMUstate(s)

    def serialize_state(self, s) -> bytes:
        return self.slave.serializeFMUState(s) if self.fmi3 else self.slave.serializeFMUstate(s)

    def deserialize_state(self, b: bytes):
        return self.slave.deserializeFMUState(b) if self.fmi3 else self.slave.deSerializeFMUstate(b)

    def start(self, params: dict | None = None, inputs: dict | None = None,
              stop_time: float | None = None):
        """setupExperiment(0), enter initialization, set, exit initialization.
        FMI 3.0: the structural parameters in `params` (UInt64: n_walls, n_spheres) are
        set first, in Configuration Mode (they size the arrays set afterwards)."""
        n = len(self.log.messages)
        values = {**(params or {}), **(inputs or {})}
        try:
            if self.fmi3:
                structural = {k: v for k, v in values.items()
                              if self.causality.get(k) == "structuralParameter"}
                if structural:
                    self.slave.enterConfigurationMode()
                    self.set(structural)
                    self.slave.exitConfigurationMode()
                values = {k: v for k, v in values.items() if k not in structural}
                self.slave.enterInitializationMode(startTime=0.0, stopTime=stop_time)
            else:
                self.slave.setupExperiment(startTime=0.0, stopTime=stop_time)
                self.slave.enterInitializationMode()
            self.set(values)
            self.slave.exitInitializationMode()
        except Exception as e:
            errors = [m[3] for m in self.log.messages[n:] if m[1] in ("ERROR", "FATAL")]
            raise FmuError(e, errors) from e

    def close(self):
        """Terminate (if the instance can) and free it."""
        try:
            self.slave.terminate()
        except Exception:
            pass  # e.g. the instance is in the Error state: freeing is still allowed
        self.slave.freeInstance()


@dataclass
class CoSimulation:
    """The closed loop controller FMU -> plant FMU -> controller FMU at a fixed
    communication step. `start` = the plant's initial position (the controller's
    initial inputs are the plant's initial outputs: w(0) = p(0))."""

    controller_fmu: str | Path
    plant_fmu: str | Path
    step: float = 1e-3
    controller_params: dict = field(default_factory=dict)
    plant_params: dict = field(default_factory=dict)
    reference: tuple = PAPER_REFERENCE
    log: Log = field(default_factory=Log)
    stop_time: float | None = None
    name: str = "loop"

    def __post_init__(self):
        self.plant = Fmu(self.plant_fmu, f"{self.name}.plant", self.log)
        self.controller = Fmu(self.controller_fmu, f"{self.name}.controller", self.log)
        try:
            self.plant.start(self.plant_params, stop_time=self.stop_time)
            self.x = self.plant.get(STATE)
            self.controller.start(
                self.controller_params,
                {**dict(zip(STATE, self.x)), **dict(zip(REFERENCE, self.reference))},
                stop_time=self.stop_time,
            )
        except Exception:
            self.close()
            raise
        self.k = 0
        self._x_vr = self.controller.refs(STATE)
        self._out_vr = self.controller.refs(OUTPUTS)
        self._active_vr = [self.controller.vr["active_constraint"]]
        self._cmd_vr = self.plant.refs(COMMAND)
        self._state_vr = self.plant.refs(STATE)

    @property
    def t(self) -> float:
        return self.k * self.step

    def sample(self) -> list:
        """One communication step: the row of time t (the measured state at t, the
        reference and the controller's outputs for [t, t + h)); the plant advances to
        t + h."""
        t, h = self.t, self.step
        c, p = self.controller, self.plant
        c.set_reals(self._x_vr, self.x)
        c.do_step(t, h)
        out = c.get_reals(self._out_vr)
        active = c.get_ints(self._active_vr)[0]
        p.set_reals(self._cmd_vr, out[:4])
        p.do_step(t, h)
        row = [t, *self.x, *self.reference, *out, active]
        self.x = p.get_reals(self._state_vr)
        self.k += 1
        return row

    def samples(self, n: int) -> np.ndarray:
        """`n` rows (COLUMNS), from the current time."""
        return np.array([self.sample() for _ in range(n)], dtype=float).reshape(n, len(COLUMNS))

    def run(self, duration: float) -> np.ndarray:
        """`round(duration / step)` rows, from the current time."""
        return self.samples(round(duration / self.step))

    def set_reference(self, r_x, r_y, r_z, phi):
        self.reference = (r_x, r_y, r_z, phi)
        self.controller.set(dict(zip(REFERENCE, self.reference)))

    # FMU state of both instances (and the loop's own: k and the last plant outputs)
    def get_state(self):
        return (self.controller.get_state(), self.plant.get_state(), self.k, list(self.x))

    def set_state(self, s):
        self.controller.set_state(s[0])
        self.plant.set_state(s[1])
        self.k, self.x = s[2], list(s[3])

    def free_state(self, s):
        self.controller.free_state(s[0])
        self.plant.free_state(s[1])

    def close(self):
        for f in ("controller", "plant"):
            if hasattr(self, f):
                try:
                    getattr(self, f).close()
                except Exception:
                    pass


def fly(controller_fmu, plant_fmu, duration: float = 60.0, step: float = 1e-3,
        controller_params=None, plant_params=None, reference=PAPER_REFERENCE,
        log: Log | None = None) -> np.ndarray:
    """Fly `duration` seconds from the plant's initial state; rows as COLUMNS plus a
    final row at t = duration (as the Rust `sim::fly`: samples 0..=n)."""
    sim = CoSimulation(controller_fmu, plant_fmu, step, dict(controller_params or {}),
                       dict(plant_params or {}), tuple(reference), log or Log())
    try:
        return sim.samples(round(duration / step) + 1)
    finally:
        sim.close()


def col(rows: np.ndarray, name: str) -> np.ndarray:
    return rows[:, COLUMNS.index(name)]


def geometry(params: dict | None = None, start: dict | None = None):
    """Walls [(c, d)] and spheres [(centre, R)] of a controller parameter set
    (start values of the FMU's modelDescription, overridden by `params`)."""
    p = dict(start or {})
    p.update(params or {})
    if "wall_c" in p:  # FMI 3.0: arrays (n_walls x 3, n_walls, ...)
        c = np.reshape(np.asarray(p["wall_c"], dtype=float), (-1, 3))[: int(p["n_walls"])]
        d = np.ravel(np.asarray(p["wall_d"], dtype=float))[: int(p["n_walls"])]
        walls = [(ci / np.linalg.norm(ci), di / np.linalg.norm(ci)) for ci, di in zip(c, d)]
        c0 = np.reshape(np.asarray(p["sphere_center"], dtype=float), (-1, 3))[: int(p["n_spheres"])]
        r = np.ravel(np.asarray(p["sphere_R"], dtype=float))[: int(p["n_spheres"])]
        return walls, list(zip(c0, r))
    walls = []
    for i in range(1, int(p["n_walls"]) + 1):
        c = np.array([p[f"wall{i}_c_{a}"] for a in "xyz"])
        n = np.linalg.norm(c)
        walls.append((c / n, p[f"wall{i}_d"] / n))
    spheres = [
        (np.array([p[f"sphere{i}_{a}"] for a in "xyz"]), p[f"sphere{i}_R"])
        for i in range(1, int(p["n_spheres"]) + 1)
    ]
    return walls, spheres


def start_values(fmu_path) -> dict:
    md = read_model_description(str(fmu_path))
    conv = {"Real": float, "Integer": int, "Float64": float, "Int32": int, "UInt64": int}

    def value(v):
        if v.dimensions:  # FMI 3.0 array: the start attribute lists the elements
            return [float(x) for x in str(v.start).split()]
        return conv[v.type](v.start)

    return {v.name: value(v) for v in md.modelVariables
            if v.start is not None and v.type in conv}


def summary(rows: np.ndarray, controller_fmu, controller_params=None,
            target=(0.0, 80.0, 0.0), tolerance: float = 0.1) -> dict:
    """The SPEC section 8 metrics of a flight (point vehicle)."""
    p = start_values(controller_fmu)
    p.update(controller_params or {})
    walls, spheres = geometry(p)
    pos = rows[:, [COLUMNS.index(a) for a in ("p_x", "p_y", "p_z")]]
    vel = rows[:, [COLUMNS.index(a) for a in ("v_x", "v_y", "v_z")]]
    thrust = col(rows, "T")
    torque = np.linalg.norm(rows[:, [COLUMNS.index(a) for a in ("tau_x", "tau_y", "tau_z")]], axis=1)
    alpha = col(rows, "alpha_err_deg")
    wall_d = np.min([pos @ c + d for c, d in walls], axis=0) if walls else np.full(len(rows), np.inf)
    sph_d = (np.min([np.linalg.norm(pos - c0, axis=1) - r for c0, r in spheres], axis=0)
             if spheres else np.full(len(rows), np.inf))
    target = np.asarray(target)
    outside = (np.linalg.norm(pos - target, axis=1) >= tolerance) | (np.linalg.norm(vel, axis=1) >= tolerance)
    last_out = np.nonzero(outside)[0]
    reached = not outside[-1]
    dt = rows[1, 0] - rows[0, 0]
    return {
        "reached": bool(reached),
        "time_to_goal_s": (float(rows[last_out[-1], 0] + dt) if len(last_out) else 0.0) if reached else None,
        "final_position": pos[-1].tolist(),
        "final_speed": float(np.linalg.norm(vel[-1])),
        "min_wall_distance_m": float(wall_d.min()),
        "min_obstacle_distance_m": float(sph_d.min()),
        "max_thrust_N": float(thrust.max()),
        "max_torque_Nm": float(torque.max()),
        "max_attitude_error_deg": float(alpha.max()),
        "violations": {
            "thrust": int(np.sum(thrust > p["T_max"])),
            "torque": int(np.sum(torque > p["tau_max"])),
            "attitude": int(np.sum(alpha > p["dalpha_deg"])),
            "wall": int(np.sum(wall_d < 0.0)),
            "obstacle": int(np.sum(sph_d < 0.0)),
        },
    }


def write_csv(rows: np.ndarray, path: Path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([repr(float(x)) for x in r[:-1]] + [int(r[-1])])


def plot(rows: np.ndarray, controller_fmu, path: Path, controller_params=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = start_values(controller_fmu)
    p.update(controller_params or {})
    walls, spheres = geometry(p)
    t = col(rows, "t")
    fig = plt.figure(figsize=(12, 8))
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(col(rows, "p_y"), col(rows, "p_x"), label="p (vehicle)")
    ax.plot(col(rows, "w_y"), col(rows, "w_x"), "--", label="w (applied reference)")
    ax.plot([rows[-1, COLUMNS.index("r_y")]], [rows[-1, COLUMNS.index("r_x")]], "k*", ms=12, label="r")
    for c0, r in spheres:
        ax.add_patch(plt.Circle((c0[1], c0[0]), r, color="tab:red", alpha=0.3, label="sphere (z = 0 slice)"))
    py, px = col(rows, "p_y"), col(rows, "p_x")
    ys_all, xs_all = [py.min(), py.max()], [px.min(), px.max()]
    for c, d in walls:  # show each wall near the start: the foot of the perpendicular
        foot = rows[0, 1:4] - (c @ rows[0, 1:4] + d) * c
        ys_all.append(foot[1])
        xs_all.append(foot[0])
    lo = np.array([min(ys_all), min(xs_all)]) - 10.0
    hi = np.array([max(ys_all), max(xs_all)]) + 10.0
    ys = np.linspace(lo[0], hi[0], 2)
    for i, (c, d) in enumerate(walls):
        if abs(c[0]) > 1e-9:  # c_x x + c_y y + d = 0 in the plane z = 0
            ax.plot(ys, -(c[1] * ys + d) / c[0], "k-", lw=2, label="wall (c^T p + d = 0)" if i == 0 else None)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("y [m]")
    ax.set_ylabel("x [m]")
    ax.set_title("top view (z = 0)")
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="best", fontsize=8)
    torque = np.linalg.norm(rows[:, [COLUMNS.index(a) for a in ("tau_x", "tau_y", "tau_z")]], axis=1)
    for k, (y, lim, label) in enumerate([
        (col(rows, "T"), p["T_max"], "T [N]"),
        (torque, p["tau_max"], "|tau| [N m]"),
        (col(rows, "alpha_err_deg"), p["dalpha_deg"], "attitude error [deg]"),
    ]):
        a = fig.add_subplot(3, 2, 2 * k + 2)
        a.plot(t, y)
        a.axhline(lim, color="tab:red", ls="--", label="limit")
        a.set_ylabel(label)
        a.legend(loc="upper right", fontsize=8)
    a.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    d = default_fmu_dir()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controller", default=d / "uav_erg_controller.fmu", type=Path)
    ap.add_argument("--plant", default=d / "uav_plant.fmu", type=Path)
    ap.add_argument("--out", default=Path("."), type=Path, help="output directory")
    ap.add_argument("--duration", default=60.0, type=float, help="[s]")
    ap.add_argument("--step", default=1e-3, type=float, help="communication step [s]")
    ap.add_argument("--verbose", action="store_true", help="print the FMUs' log messages")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless r* is reached with no constraint violated")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    log = Log(echo=a.verbose)
    t0 = time.perf_counter()
    rows = fly(a.controller, a.plant, a.duration, a.step, log=log)
    wall = time.perf_counter() - t0
    write_csv(rows, a.out / "closed_loop.csv")
    plot(rows, a.controller, a.out / "closed_loop.png")
    s = summary(rows, a.controller)
    for k, v in s.items():
        print(f"{k}: {v}")
    print(f"wall_clock_s: {wall:.2f}")
    print(f"wrote {a.out / 'closed_loop.csv'} and {a.out / 'closed_loop.png'}")
    ok = s["reached"] and not any(s["violations"].values())
    return 1 if a.check and not ok else 0


if __name__ == "__main__":
    sys.exit(main())
