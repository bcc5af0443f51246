"""`Governor.step` matches the core's `Governor::step` on 1000 random states, bit for
bit: the reference values come from python/examples/step_reference.rs, which calls the
core directly (no binding)."""

from __future__ import annotations

import subprocess

import numpy as np
import uav_erg

from conftest import PAPER, step_reference

N = 1000


def random_inputs(rng: np.random.Generator, n: int) -> np.ndarray:
    """Rows of p v q omega r phi w theta around the paper's geometry: half of them
    anywhere (fast, tilted, spinning: attitude and torque margins bind), half near
    hover with w close to p and near the wall or the sphere (their margins bind)."""
    m = n // 2
    p = rng.uniform([-20, -10, -8], [30, 45, 8], (n, 3))
    # near hover: p by the sphere (centre (0, 23, 0), R 8) or the wall (x + y = -60)
    side = rng.integers(0, 2, n - m)
    p[m:] = np.where(side[:, None] == 0,
                     np.array([0.0, 23.0, 0.0]) + (8.25 + rng.uniform(0.02, 1.5, (n - m, 1))) * np.array([0.0, -1.0, 0.0]),
                     np.array([-30.0, -30.0, 0.0]) + rng.uniform(0.02, 1.5, (n - m, 1)) * np.array([0.7071067811865476, 0.7071067811865476, 0.0]))
    p[m:] += rng.normal(0.0, 0.05, (n - m, 3))
    v = rng.normal(0.0, 3.0, (n, 3))
    v[m:] *= 0.05
    q = rng.normal(size=(n, 4))
    yaw = rng.uniform(-np.pi, np.pi, n - m)
    q[m:] = np.column_stack([np.cos(yaw / 2), np.zeros(n - m), np.zeros(n - m), np.sin(yaw / 2)])
    q[m:] += rng.normal(0.0, 0.01, (n - m, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    omega = rng.normal(0.0, 2.0, (n, 3))
    omega[m:] *= 0.01
    r = rng.uniform([-30, -10, -10], [30, 90, 10], (n, 3))
    phi = rng.uniform(-np.pi, np.pi, (n, 1))
    w = p + rng.normal(0.0, 2.0, (n, 3))
    w[m:] = p[m:] + rng.normal(0.0, 0.05, (n - m, 3))
    theta = rng.uniform(-np.pi, np.pi, (n, 1))
    theta[m:, 0] = yaw + rng.normal(0.0, 0.01, n - m)
    return np.hstack([p, v, q, omega, r, phi, w, theta])


def test_step_matches_core_on_random_states():
    rows = random_inputs(np.random.default_rng(13), N)
    text = "\n".join(" ".join(repr(float(x)) for x in row) for row in rows) + "\n"
    out = subprocess.run([str(step_reference()), str(PAPER)], input=text, capture_output=True, text=True, check=True)
    ref = np.array([[int(h, 16) for h in line.split()] for line in out.stdout.splitlines()], dtype=np.uint64)
    assert ref.shape == (N, 21)

    design = uav_erg.Design(uav_erg.Scenario.from_file(PAPER))
    got = np.empty_like(ref)
    actives = set()
    for i, row in enumerate(rows):
        x, r, phi, w, theta = row[:13], row[13:16], row[16], row[17:20], row[20]
        g = uav_erg.Governor.at(design, w, theta)
        o = g.step(x, r, phi)
        vals = [o.thrust, *o.torque, *o.w, o.theta, o.delta_w, o.delta_theta, o.alpha_err, float(o.active),
                o.v_out, o.v_in, o.phi_in, o.v_t, o.v_w, *g.w, g.theta]
        got[i] = np.array(vals, dtype=np.float64).view(np.uint64)
        actives.add(o.active_name)
    bad = np.argwhere(got != ref)
    assert bad.size == 0, f"first differing (state, value): {bad[:5].tolist()}"
    # the states exercise several margins, not one branch
    assert {"attitude", "torque", "wall[0]", "sphere[0]"} <= actives, actives


def test_dict_state_equals_flat_state():
    s = uav_erg.Scenario.paper()
    d = uav_erg.Design(s)
    x = s.initial_state()
    a = uav_erg.Governor(d, x).step(x, [0.0, 80.0, 0.0], np.pi)
    b = uav_erg.Governor(d, {"p": x[0:3], "v": x[3:6], "q": x[6:10], "omega": x[10:13]}).step(
        np.array(x), np.array([0.0, 80.0, 0.0]), np.pi)
    assert (a.thrust, a.torque, a.w, a.delta_w, a.active) == (b.thrust, b.torque, b.w, b.delta_w, b.active)


def test_replays_the_cli_flight_commands():
    """Stepping one Governor through the recorded states of a Python flight gives the
    recorded commands and applied references (the flight's own governor, replayed)."""
    s = uav_erg.Scenario.paper()
    f = uav_erg.fly(s)
    tr = f["trajectory"]
    n = 3000
    X = np.column_stack([tr[c][:n] for c in ["p_x", "p_y", "p_z", "v_x", "v_y", "v_z", "q_w", "q_x", "q_y", "q_z",
                                            "omega_x", "omega_y", "omega_z"]])
    g = uav_erg.Governor(uav_erg.Design(s), X[0])
    for k in range(n):
        o = g.step(X[k], (tr["r_x"][k], tr["r_y"][k], tr["r_z"][k]), tr["phi"][k])
        assert o.thrust == tr["T"][k] and o.torque == (tr["tau_x"][k], tr["tau_y"][k], tr["tau_z"][k]), k
        assert o.w == (tr["w_x"][k], tr["w_y"][k], tr["w_z"][k]) and o.theta == tr["theta"][k], k
        assert o.active == tr["active_constraint"][k] and o.delta_w == tr["delta_w"][k], k
