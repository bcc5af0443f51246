"""Fly the paper scenario (scenarios/paper.toml) in RotorPy's Environment with the ERG.

RotorPy's Multirotor (rotor speed dynamics, rotor and frame drag; cmd_ctbm) with the
paper vehicle (2 kg, J = diag(0.0082, 0.0082, 0.0164), T_max 39.24 N from the
scenario's [rotors] section), uav_erg.rotorpy.ERGController (the Rust core's cascade and
ERG, frames converted by uav_erg.frames), 1 kHz. Prints whether it reached r* and the
smallest distances of the vehicle's ball (radius 0.25 m) to the wall and the sphere,
computed from RotorPy's trajectory.

Usage: python python/examples/rotorpy_paper.py [--t-final 40] [--plot out.png]
(about 2-8 ms per 1 ms step: RotorPy integrates each step with scipy's RK45)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import uav_erg
from uav_erg import frames
from uav_erg import rotorpy as urp

ROOT = Path(__file__).resolve().parents[2]


def metrics(scenario: uav_erg.Scenario, res: dict) -> dict:
    """Reached / time to goal and wall and sphere distances of RotorPy's trajectory."""
    d = scenario.to_dict()
    x = np.array([frames.vec(p) for p in res["state"]["x"]])  # uav-erg frame (z down)
    t = res["time"]
    rad = scenario.bounding_radius
    out = {"t_final": float(t[-1])}
    for i, w in enumerate(d["walls"]):
        c = np.array(w["c"])
        dist = (x @ c + w["d"]) / np.linalg.norm(c) - rad
        out[f"wall{i}_min_m"], out[f"wall{i}_violations"] = float(dist.min()), int((dist < 0).sum())
    for j, s in enumerate(d["spheres"]):
        dist = np.linalg.norm(x - np.array(s["center"]), axis=1) - s["R"] - rad
        out[f"sphere{j}_min_m"], out[f"sphere{j}_violations"] = float(dist.min()), int((dist < 0).sum())
    r, _ = scenario.reference_at(float(t[-1]))
    err = np.linalg.norm(x - np.array(r), axis=1)
    inside = err < d["tolerance_m"]
    out["reached"] = bool(inside[-1])
    out["time_to_goal_s"] = float(t[len(inside) - np.argmin(inside[::-1])]) if inside[-1] else None
    out["final_error_m"] = float(err[-1])
    out["max_thrust_N"] = float(np.max(res["control"]["cmd_thrust"]))
    out["max_torque_Nm"] = float(np.max(np.linalg.norm(res["control"]["cmd_moment"], axis=1)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper.toml")
    ap.add_argument("--t-final", type=float, default=40.0)
    ap.add_argument("--plot", type=Path, default=None, help="save a top view (needs matplotlib)")
    a = ap.parse_args()
    s = uav_erg.Scenario.from_file(a.scenario)
    t0 = time.perf_counter()
    res = urp.fly(s, t_final=a.t_final)
    m = metrics(s, res)
    m["wall_clock_s"] = round(time.perf_counter() - t0, 1)
    for k, v in m.items():
        print(f"{k:>20}: {v}")
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        x = np.array([frames.vec(p) for p in res["state"]["x"]])
        fig, ax = plt.subplots(figsize=(6, 6))
        ax.plot(x[:, 1], x[:, 0], label="RotorPy + ERG")
        d = s.to_dict()
        sp = d["spheres"][0]
        ax.add_patch(plt.Circle((sp["center"][1], sp["center"][0]), sp["R"], color="r", alpha=0.3))
        ys = np.linspace(-10, 90, 2)
        w = d["walls"][0]
        ax.plot(ys, (-w["d"] - w["c"][1] * ys) / w["c"][0], "k-", label="wall")
        ax.set_xlabel("y [m] (east)")
        ax.set_ylabel("x [m] (north)")
        ax.set_aspect("equal")
        ax.legend()
        fig.savefig(a.plot, dpi=100)
        print(f"-> {a.plot}")


if __name__ == "__main__":
    main()
