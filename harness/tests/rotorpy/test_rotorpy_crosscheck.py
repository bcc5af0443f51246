"""The quadrotor plant (`--plant quadrotor`) against RotorPy's `Multirotor`, open loop.

The same vehicle (read from one scenario TOML), the same start and the same rotor-speed
schedule are run in RotorPy 3.0 (`control_abstraction='cmd_motor_speeds'`, aero on,
k_z = k_h = k_flap = 0, solve_ivp RK45 at rtol = atol = 1e-10: RotorPy's own model,
integrated tightly) and in our plant (the `quad_open_loop` example: rapier body, exact
motor lag, forces at the hubs). Frames: RotorPy is z-up world / FLU body with a
scalar-last quaternion; ours is z-down / FRD, scalar-first. The map is the rotation
M = diag(1, -1, -1) (pi about x) on world and body alike: p = M p_rp, v = M v_rp,
omega = M omega_rp, R = M R_rp M; rotor i at r_i (FRD) is RotorPy's rotor at M r_i
with rotor_directions = -s_i (our s_i = +1, counter-clockwise seen from above, gives
+k_m w^2 about +z FRD = -z FLU).

Tolerances (stated, measured with margin): rapier integrates semi-implicit Euler,
first order in the physics step, so the two must agree to
  1 ms step:    |dp| < 1 cm, attitude < 5 mrad, |dv| < 2 cm/s, rotor speeds < 1e-6 relative
(measured over the 2 s run: 5.0 mm, 2.2 mrad, 7 mm/s, 5e-11; at 0.25 ms: 1.2 mm, 0.54 mrad)
and the position and attitude differences must shrink at least 2.5x when the step goes
from 1 ms to 0.25 ms (a different force model would not converge to RotorPy).
"""

import os
import pathlib
import subprocess
import tomllib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

ROOT = pathlib.Path(__file__).resolve().parents[3]
M = np.diag([1.0, -1.0, -1.0])
H = 1 / np.sqrt(2)
# our rotor table's directions and spins (harness/src/quad/params.rs QUAD_X, PX4 quad-X)
QUAD_X_DIRS = np.array([[H, H, 0], [-H, -H, 0], [H, -H, 0], [-H, H, 0]])
QUAD_X_SPIN = np.array([1, 1, -1, -1])
DURATION = 2.0
HOLD = 0.01


def binary():
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    exe = pathlib.Path(target) / "release" / "examples" / "quad_open_loop"
    if not exe.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-p", "uav-erg-harness", "--example", "quad_open_loop"],
            cwd=ROOT, check=True,
        )
    return exe


def scenario_text(plant_step):
    """paper.toml with 30 ms motors (the lag matters), a moving, spinning start (the drag
    terms matter) and the physics step asked for."""
    text = (ROOT / "scenarios" / "paper.toml").read_text()
    text = text.replace("tau_m = 0.001", "tau_m = 0.03")
    text = text.replace(
        "[initial]\np = [0.0, 0.0, 0.0]\nyaw_deg = 0.0",
        "[initial]\np = [1.0, -2.0, -5.0]\nv = [4.0, -3.0, 1.0]\nyaw_deg = 30.0\nomega = [0.3, -0.2, 0.5]",
    )
    assert "v = [4.0, -3.0, 1.0]" in text and "tau_m = 0.03" in text
    return text + f"\n[sim]\nplant_step_s = {plant_step}\n"


def schedule(w_hover):
    """Rotor speed commands held for HOLD: hover +- a few percent, a different phase per
    rotor (roll, pitch and yaw all move), and one rotor briefly driven to w_max (clipped)."""
    t = np.arange(0.0, DURATION + HOLD / 2, HOLD)
    w = np.empty((len(t), 4))
    for i in range(4):
        w[:, i] = w_hover * (1 + 0.04 * np.sin(2 * np.pi * (1.1 + 0.3 * i) * t + 0.7 * i))
    w[(t > 1.2) & (t < 1.3), 2] = 900.0  # above w_max = 800: both clip to 800
    return t, w


def run_ours(tmp, text, t, w):
    sc = tmp / "scenario.toml"
    sc.write_text(text)
    sched = tmp / "schedule.csv"
    sched.write_text("t,w1,w2,w3,w4\n" + "".join(
        ",".join(repr(float(x)) for x in (ti, *wi)) + "\n" for ti, wi in zip(t, w)))
    out = subprocess.run([binary(), sc, sched], check=True, capture_output=True, text=True).stdout
    return np.loadtxt(out.splitlines(), delimiter=",", skiprows=1)


def run_rotorpy(cfg, t, w):
    from rotorpy.vehicles.multirotor import Multirotor

    veh, rot, ini = cfg["vehicle"], cfg["rotors"], cfg["initial"]
    J = np.array(veh["J"])
    r = rot["arm_m"] * QUAD_X_DIRS
    params = {
        "mass": veh["m"], "Ixx": J[0, 0], "Iyy": J[1, 1], "Izz": J[2, 2],
        "Ixy": J[0, 1], "Ixz": J[0, 2], "Iyz": J[1, 2],
        "num_rotors": 4, "rotor_radius": 0.127,
        "rotor_pos": {f"r{i + 1}": M @ r[i] for i in range(4)},
        "rotor_directions": -QUAD_X_SPIN,
        "rI": np.zeros(3),
        "c_Dx": rot["c_d"][0], "c_Dy": rot["c_d"][1], "c_Dz": rot["c_d"][2],
        "k_eta": rot["k_f"], "k_m": rot["k_m"], "k_d": rot["k_d"],
        "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": rot["tau_m"],
        "rotor_speed_min": rot["w_min"], "rotor_speed_max": rot["w_max"],
        "motor_noise_std": 0.0,
    }
    w_h = np.sqrt(veh["m"] * veh["g"] / (4 * rot["k_f"]))
    R0 = Rotation.from_euler("z", np.radians(ini["yaw_deg"])).as_matrix()  # ours, FRD / z-down
    state = {
        "x": M @ np.array(ini["p"], float),
        "v": M @ np.array(ini["v"], float),
        "q": Rotation.from_matrix(M @ R0 @ M).as_quat(),  # [x, y, z, w]
        "w": M @ np.array(ini["omega"], float),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, w_h),
    }
    vehicle = Multirotor(params, initial_state=state, control_abstraction="cmd_motor_speeds",
                         aero=True, integrator_kwargs={"method": "RK45", "rtol": 1e-10, "atol": 1e-10})
    rows = []

    def emit(ti, s):
        R = M @ Rotation.from_quat(s["q"]).as_matrix() @ M
        qx, qy, qz, qw = Rotation.from_matrix(R).as_quat()
        rows.append([ti, *(M @ s["x"]), *(M @ s["v"]), qw, qx, qy, qz, *(M @ s["w"]), *s["rotor_speeds"]])

    emit(t[0], state)
    for k in range(len(t) - 1):
        state["wind"] = np.zeros(3)
        state = vehicle.step(state, {"cmd_motor_speeds": w[k]}, t[k + 1] - t[k])
        emit(t[k + 1], state)
    return np.array(rows)


def attitude_error(a, b):
    """Rotation angle between scalar-first quaternions, row by row."""
    dot = np.abs(np.sum(a * b, axis=1)).clip(0, 1)
    return 2 * np.arccos(dot)


def errors(ours, ref):
    return {
        "p": np.linalg.norm(ours[:, 1:4] - ref[:, 1:4], axis=1).max(),
        "v": np.linalg.norm(ours[:, 4:7] - ref[:, 4:7], axis=1).max(),
        "att": attitude_error(ours[:, 7:11], ref[:, 7:11]).max(),
        "omega": np.linalg.norm(ours[:, 11:14] - ref[:, 11:14], axis=1).max(),
        "rotor": (np.abs(ours[:, 14:18] - ref[:, 14:18]) / ref[:, 14:18]).max(),
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cfg = tomllib.loads(scenario_text(1e-3))
    w_h = np.sqrt(cfg["vehicle"]["m"] * cfg["vehicle"]["g"] / (4 * cfg["rotors"]["k_f"]))
    t, w = schedule(w_h)
    ref = run_rotorpy(cfg, t, w)
    out = {}
    for step in (1e-3, 2.5e-4):
        out[step] = run_ours(tmp_path_factory.mktemp(f"step{step}"), scenario_text(step), t, w)
    return ref, out


def test_the_trajectories_leave_hover(runs):
    """The run exercises the model: it moves metres, tilts and spins, drag acts."""
    ref, _ = runs
    travel = np.linalg.norm(ref[-1, 1:4] - ref[0, 1:4])
    tilt = attitude_error(ref[:, 7:11], np.tile(ref[0, 7:11], (len(ref), 1))).max()
    assert travel > 3.0 and tilt > 0.1, (travel, tilt)
    # the clipped command: rotor 3 accelerates towards w_max = 800 (towards 900 unclipped)
    assert 780.0 < ref[:, 16].max() < 800.0


def test_our_plant_matches_rotorpy_within_the_stated_tolerance(runs):
    ref, out = runs
    e = errors(out[1e-3], ref)
    print("\n1 ms step vs RotorPy:", {k: f"{v:.3e}" for k, v in e.items()})
    assert e["p"] < 1e-2 and e["att"] < 5e-3 and e["v"] < 2e-2, e
    assert e["rotor"] < 1e-6, e


def test_the_difference_shrinks_with_the_physics_step(runs):
    ref, out = runs
    coarse, fine = errors(out[1e-3], ref), errors(out[2.5e-4], ref)
    print("\n0.25 ms step vs RotorPy:", {k: f"{v:.3e}" for k, v in fine.items()})
    assert fine["p"] < coarse["p"] / 2.5, (coarse, fine)
    assert fine["att"] < coarse["att"] / 2.5, (coarse, fine)
