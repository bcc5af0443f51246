"""Every parameter of SPEC section 9, set through fmpy, changes the behaviour it
should. Each check is physical where the parameter has a direct effect:

- vehicle and gains: the thrust and torque laws at one sample (eq. 10, eq. 14);
- limits: closed-loop peaks below the new limit;
- ERG margins (kappa_*, dGamma_*): at sample 0 (same state for both runs) the margin
  becomes the active one and Delta_w / Delta_theta scale as eqs. 33-52 say, and w or
  theta advance by erg_step * Delta (eq. 29);
- navigation field (eta_w, eta_theta, zeta, delta, circulation_a): the w path;
- walls/spheres (all 4 slots, every component): the margin of that slot follows
  (signed distance)^2 (Gamma_W, eq. 48; Gamma_obs, eq. 52), and closed-loop paths.

Parameters whose effect is only inside the offline design (epsilon, eta and the
inertia J, which the control laws do not use) are shown to reach the design (the
logDesign report) *and* to change a margin in the expected direction.

Every check runs on the FMI 2.0 and the FMI 3.0 controller. The checks name the
walls and spheres by their FMI 2.0 scalars (`wall2_d`); under FMI 3.0 `for_version`
turns them into the arrays `wall_c`, `wall_d`, `sphere_center`, `sphere_R` (rows
1..n_walls / n_spheres), and the FMI 3.0 array parameters are checked by the slot
checks of their elements.
"""

import math
import re

import numpy as np
import pytest
from conftest import CONTROLLER, PAIRS, baseline, controller_samples

import closed_loop as cl
from test_rotors import NO_DRAG, ROTOR_OUTPUTS, effectiveness, fly_rotors

H = 1e-3
DEFAULTS = cl.start_values(CONTROLLER)
M, G, KP, KD, HP, HD = (DEFAULTS[k] for k in ("m", "g", "kp", "kd", "hp", "hd"))
DALPHA = math.radians(DEFAULTS["dalpha_deg"])
#: the FMI version the running check drives (set by the tests below)
VERSION = {"current": "fmi2"}
SLOT = re.compile(r"(wall|sphere)([1-4])_(.+)")


def for_version(params):
    """`params` (FMI 2.0 names) for the current version's controller: under FMI 3.0
    the wall/sphere scalars become rows of the arrays (unnamed elements of the used
    rows at their FMI 2.0 start values)."""
    if not params or VERSION["current"] == "fmi2":
        return params
    out = {k: v for k, v in params.items() if not SLOT.match(k)}
    full = {**DEFAULTS, **params}
    for kind, count, arrays in (
        ("wall", "n_walls", {"wall_c": ["c_x", "c_y", "c_z"], "wall_d": ["d"]}),
        ("sphere", "n_spheres", {"sphere_center": ["x", "y", "z"], "sphere_R": ["R"]}),
    ):
        touched = count in params or any(SLOT.match(k) and k.startswith(kind) for k in params)
        n = int(full[count])
        if touched and n > 0:
            for name, comps in arrays.items():
                out[name] = [[full[f"{kind}{i}_{c}"] for c in comps] for i in range(1, n + 1)]
    return out


def controller():
    return PAIRS[VERSION["current"]][0]


def samples(params=None, init=None, step_inputs=None, **kw):
    return controller_samples(for_version(params), init, step_inputs,
                              version=VERSION["current"], **kw)


def fly(duration, controller_params=None, **kw):
    return cl.fly(*PAIRS[VERSION["current"]], duration,
                  controller_params=for_version(controller_params), **kw)


def baseline_of(duration):
    return baseline(duration, VERSION["current"])


def first(params=None, init=None, step=None, n=1, **kw):
    return samples(params, init, step, n=n, **kw)


def design_log(params):
    log = cl.Log()
    samples(params, n=1, log=log, categories=["logDesign"])
    return "\n".join(m[3] for m in log.messages)


def tightening(params):
    """How far the design moves the walls and grows the spheres [m] (logDesign): the
    certificate's sampled excursion of the cascade, the noise reserve, the robust bound."""
    log = design_log(params)
    return float(re.search(r"walls moved and spheres grown by ([0-9.eE+-]+) m", log).group(1))


def window(rows, t_end):
    return rows[cl.col(rows, "t") <= t_end + 1e-9]


# ---------------------------------------------------------------- vehicle and gains

def check_m():
    # eq. 10 at rest: T = m g; with a 1 m position error: T = m sqrt(g^2 + kp^2)
    assert first({"m": 3.0})[0]["T"] == pytest.approx(3.0 * G, rel=1e-12)
    assert first({"m": 3.0}, step={"p_x": 1.0})[0]["T"] == pytest.approx(3.0 * math.hypot(G, KP), rel=1e-12)


def check_g():
    assert first({"g": 9.0})[0]["T"] == pytest.approx(M * 9.0, rel=1e-12)
    # and the hover of the closed loop with the plant's g too: stays at rest
    rows = fly(0.5, controller_params={"g": 9.0},
                  plant_params={"g": 9.0}, reference=(0, 0, 0, 0))
    assert np.max(np.abs(rows[:, 1:4])) < 1e-12


def check_kp():
    for kp in (KP, 1.5):
        t = first({"kp": kp}, step={"p_x": 1.0})[0]["T"]
        assert t == pytest.approx(M * math.hypot(G, kp), rel=1e-12)


def check_kd():
    for kd in (KD, 2.0):
        t = first({"kd": kd}, step={"v_x": 1.0})[0]["T"]
        assert t == pytest.approx(M * math.hypot(G, kd), rel=1e-12)


ROLL = {"q_w": math.cos(0.05), "q_x": math.sin(0.05), "q_y": 0.0, "q_z": 0.0}  # 0.1 rad roll


def check_hp():
    # eq. 14, omega = 0: tau = -hp q~_I, restoring and linear in hp
    a = first({"hp": HP}, step=ROLL)[0]["tau_x"]
    b = first({"hp": 2 * HP}, step=ROLL)[0]["tau_x"]
    assert a < 0 and b == pytest.approx(2 * a, rel=1e-12)
    assert a == pytest.approx(-HP * math.sin(0.05), rel=1e-9)


def check_hd():
    for hd in (HD, 5.0):
        tau = first({"hd": hd}, step={"omega_x": 0.01})[0]["tau_x"]
        assert tau == pytest.approx(-hd * 0.01, rel=1e-12)


SPIN = {"omega_x": 0.5, "omega_y": 0.5, "omega_z": 0.5}


def check_inertia(name):
    # J is used by V_In (eq. 15) and the offline design, not by the control laws: more
    # rotational energy 1/2 omega^T J omega leaves less attitude margin, so
    # Delta_theta (linear in Delta-alpha - phi_In(V_In), eq. 34) at a spinning state
    # drops when an entry of J grows (tau_max raised so that Delta_tau is not the min).
    base = {"tau_max": 10.0}
    bigger = {**base, name: DEFAULTS[name] * 1.5 if DEFAULTS[name] else 0.002}
    a = first(base, step=SPIN)[0]["delta_theta"]
    b = first(bigger, step=SPIN)[0]["delta_theta"]
    assert 0 < b < a, (a, b)
    assert first(bigger, step=SPIN)[0]["tau_x"] == first(base, step=SPIN)[0]["tau_x"]


# ---------------------------------------------------------------- limits (closed loop)

def check_T_max():
    base = window(baseline_of(5.0), 5.0)
    rows = fly(5.0, controller_params={"T_max": 19.9})
    peak, peak0 = cl.col(rows, "T").max(), cl.col(base, "T").max()
    assert peak <= 19.9 < peak0, (peak, peak0)
    assert first({"T_max": 19.9})[0]["active_constraint"] == 3  # the thrust margin binds


def check_tau_max():
    base = baseline_of(3.0)
    rows = fly(3.0, controller_params={"tau_max": 0.01})
    norm = lambda r: np.linalg.norm(r[:, [cl.COLUMNS.index(a) for a in ("tau_x", "tau_y", "tau_z")]], axis=1)
    assert norm(rows).max() <= 0.01 < norm(base).max(), (norm(rows).max(), norm(base).max())
    # Delta_tau = kappa_tau (tau_max - |tau|) (eq. 38) at rest (kappa_tau set: its start
    # 0 means the margin kind's default)
    assert first({"tau_max": 0.1, "kappa_tau": 20.0})[0]["delta_w"] == pytest.approx(20.0 * 0.1, rel=1e-12)


def check_dalpha_deg():
    base = baseline_of(8.0)
    rows = fly(8.0, controller_params={"dalpha_deg": 5.0})
    a, a0 = cl.col(rows, "alpha_err_deg").max(), cl.col(base, "alpha_err_deg").max()
    assert a <= 5.0 < a0, (a, a0)
    # Delta_theta at rest = kappa_theta Delta-alpha (eq. 34, margin not saturated)
    assert first({"dalpha_deg": 5.0})[0]["delta_theta"] == pytest.approx(math.radians(5.0), rel=1e-12)


# ---------------------------------------------------------------- offline design choices

def check_epsilon():
    auto = float(re.search(r"epsilon = ([0-9.eE+-]+)", design_log({})).group(1))
    assert 0 < auto < 1
    assert "epsilon = 0.200000" in design_log({"epsilon": 0.2})
    # epsilon shapes V_Out (eq. 11) and so Gamma_dalpha: the attitude margin changes
    a = first({"kappa_w": 1e-3})[0]
    b = first({"kappa_w": 1e-3, "epsilon": 0.2})[0]
    assert a["active_constraint"] == b["active_constraint"] == 1
    assert b["delta_w"] != a["delta_w"]


def check_eta():
    assert "eta = 5.000000e0" in design_log({"eta": 5.0})
    # eta weighs q~ in V_In (eq. 15): at a tilted state the attitude margin changes
    base = {"tau_max": 10.0}
    a = first(base, step=ROLL)[0]["delta_theta"]
    b = first({**base, "eta": 5.0}, step=ROLL)[0]["delta_theta"]
    assert a != b and a > 0 and b > 0, (a, b)


# ---------------------------------------------------------------- ERG margins at sample 0

def margin_scales(param, code, small, out="delta_w"):
    """With `param` small its margin is the minimum at sample 0 and Delta scales
    linearly with it; w (or theta) advances by erg_step * Delta (eq. 29)."""
    a = first({param: small}, n=2)
    b = first({param: 2 * small}, n=2)
    assert a[0]["active_constraint"] == b[0]["active_constraint"] == code
    assert b[0][out] == pytest.approx(2 * a[0][out], rel=1e-9)
    base = first(n=1)[0]
    assert a[0][out] < base[out]
    if out == "delta_w":  # r - w points along +y, |r - w| = 80 > eta_w
        assert a[1]["w_y"] == pytest.approx(H * a[0]["delta_w"], rel=1e-12)
    else:  # phi - theta = pi > eta_theta
        assert a[1]["theta"] == pytest.approx(H * a[0]["delta_theta"], rel=1e-12)


def check_kappa_w():
    margin_scales("kappa_w", 1, 1e-3)


def check_kappa_tau():
    margin_scales("kappa_tau", 2, 5.0)


def check_kappa_T():
    margin_scales("kappa_T", 3, 1e-3)


def check_kappa_wall():
    margin_scales("kappa_wall", 11, 1e-6)


def check_kappa_obs():
    margin_scales("kappa_obs", 21, 1e-5)


def check_kappa_theta():
    margin_scales("kappa_theta", 2, 0.1, out="delta_theta")


def check_dGamma_in():
    # Delta_alpha^w = kappa_w (Gamma - V_Out) min((Delta-alpha - phi_In) / dGamma_in, 1):
    # at rest the min is 1 unless dGamma_in > Delta-alpha
    a = first({"kappa_w": 1e-3})[0]
    b = first({"kappa_w": 1e-3, "dGamma_in": 2 * DALPHA})[0]
    assert a["active_constraint"] == b["active_constraint"] == 1
    assert b["delta_w"] == pytest.approx(a["delta_w"] / 2, rel=1e-12)


def check_dGamma_out():
    # Delta_alpha^theta = kappa_theta (Delta-alpha - phi_In) min((Gamma - V_Out) / dGamma_out, 1)
    a = first({"dGamma_out": 1e3})[0]["delta_theta"]
    b = first({"dGamma_out": 2e3})[0]["delta_theta"]
    assert b == pytest.approx(a / 2, rel=1e-12) and a < first()[0]["delta_theta"]


# ---------------------------------------------------------------- navigation field

def check_eta_w():
    # rho_w = (r - w) / max(|r - w|, eta_w) (eq. 31a): 5 m from r, eta_w = 10 halves the step
    near = {"p_y": 75.0}
    for eta_w, factor in ((1.0, 1.0), (10.0, 0.5)):
        s = first({"eta_w": eta_w}, init=near, n=2)
        assert s[1]["w_y"] - 75.0 == pytest.approx(H * s[0]["delta_w"] * factor, rel=1e-9)


def check_eta_theta():
    # rho_theta = (phi - theta) / max(|phi - theta|, eta_theta) (eq. 31b): phi - theta = pi
    for eta_theta, factor in ((0.2, 1.0), (2 * math.pi, 0.5)):
        s = first({"eta_theta": eta_theta}, n=2)
        assert s[1]["theta"] == pytest.approx(H * s[0]["delta_theta"] * factor, rel=1e-9)


def first_deviation(rows):
    """Distance of w to sphere 1's surface when w first leaves the straight line."""
    lateral = np.hypot(cl.col(rows, "w_x"), cl.col(rows, "w_z"))
    k = int(np.argmax(lateral > 1e-6))
    assert lateral[k] > 1e-6
    return 23.0 - cl.col(rows, "w_y")[k] - 8.0


def check_zeta():
    # repulsion and circulation start at distance zeta from the sphere (eq. 53-55)
    for zeta in (5.0, 8.0):
        rows = baseline_of(10.0) if zeta == 5.0 else fly(10.0, controller_params={"zeta": zeta})
        assert first_deviation(rows) == pytest.approx(zeta, abs=0.05)


NEAR_WALL = {"n_spheres": 0, "wall1_c_x": 0.0, "wall1_c_y": -1.0, "wall1_c_z": 0.0, "wall1_d": 3.0}  # y <= 3


def check_delta():
    # r = (0, 80, 0) beyond the wall y <= 3: w rests where the wall's repulsion balances
    # the attraction, delta from the wall as the design tightened it (eq. 50)
    t = tightening(NEAR_WALL)
    assert 0.0 < t < 0.2, t
    for delta in (1.0, 2.0):
        rows = fly(10.0, controller_params={**NEAR_WALL, "delta": delta})
        assert cl.col(rows, "w_y")[-1] == pytest.approx(3.0 - t - delta, abs=0.01)
        assert cl.col(rows, "p_y").max() < 3.0


def check_circulation_a():
    # a mixes the two circulation directions (eq. 55): the side the path takes changes
    def side(rows):
        k = np.argmin(np.abs(cl.col(rows, "w_y") - 23.0))  # abeam the sphere centre
        return np.array([cl.col(rows, "w_x")[k], cl.col(rows, "w_z")[k]])
    a = side(baseline_of(12.0))
    b = side(fly(12.0, controller_params={"circulation_a": 0.0}))
    cos = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    assert np.linalg.norm(a) > 5 and np.linalg.norm(b) > 5  # both go around, outside R
    assert cos < math.cos(math.radians(45)), (a, b)


#: a slow inner loop (scenarios/paper_motors30.toml): sampled at 10 ms its cascade is
#: stable, the paper's hp, hd are refused there (design::certificate::zoh_radius)
SLOW = {"hp": 0.96, "hd": 0.12}


def check_erg_step():
    # the controller samples every erg_step: with 10 ms, T changes only every 10th ms
    rows = fly(0.2, controller_params={**SLOW, "erg_step": 0.01})
    changes = np.nonzero(np.diff(cl.col(rows, "T")))[0] + 1
    assert len(changes) > 5 and np.all(changes % 10 == 0), changes
    base = np.nonzero(np.diff(cl.col(baseline_of(0.2), "T")))[0] + 1
    assert len(base) > 150  # every 1 ms sample by default
    # and w advances by erg_step * Delta_w per sample (eq. 29)
    s = first({**SLOW, "erg_step": 0.01}, n=1, step=None)
    s2 = samples({**SLOW, "erg_step": 0.01}, n=2, step=0.01)
    assert s2[1]["w_y"] == pytest.approx(0.01 * s[0]["delta_w"], rel=1e-12)


def check_n_walls():
    # no wall margin and no repulsion with n_walls = 0: the path crosses y = 3
    assert first({**NEAR_WALL, "kappa_wall": 1e-6})[0]["active_constraint"] == 11
    s = first({**NEAR_WALL, "kappa_wall": 1e-6, "n_walls": 0})[0]
    assert s["active_constraint"] == 2 and s["delta_w"] == first()[0]["delta_w"]
    rows = fly(6.0, controller_params={**NEAR_WALL, "n_walls": 0})
    assert cl.col(rows, "w_y")[-1] > 4.0
    assert not set(cl.col(rows, "active_constraint").astype(int)) & {11, 12, 13, 14}


def check_n_spheres():
    # no sphere: the straight line through the sphere's centre (it passes inside R)
    rows = fly(12.0, controller_params={"n_spheres": 0})
    assert np.max(np.abs(cl.col(rows, "w_x"))) < 1e-9 and np.max(np.abs(cl.col(rows, "w_z"))) < 1e-9
    d = np.linalg.norm(np.column_stack([cl.col(rows, "p_x"), cl.col(rows, "p_y") - 23, cl.col(rows, "p_z")]), axis=1) - 8
    assert d.min() < 0  # with n_spheres = 1 (the paper flight) it stays > 0
    assert not set(cl.col(rows, "active_constraint").astype(int)) & {21, 22, 23, 24}


# ---------------------------------------------------------------- wall and sphere slots

START = {"p_x": 1.0, "p_y": 2.0, "p_z": 3.0}
WALL_K = {"c_x": 0.48, "c_y": -0.6, "c_z": 0.64, "d": 10.0}  # |c| = 1, distance 11.2 from START
WALL_CHANGE = {"c_x": 0.8, "c_y": -0.3, "c_z": 0.2, "d": 14.0}
SPHERE_K = {"x": 4.0, "y": -5.0, "z": 6.0, "R": 2.0}  # distance 6.19 from START
SPHERE_CHANGE = {"x": 5.0, "y": -6.5, "z": 7.0, "R": 2.5}


def wall_params(k, **change):
    p = {"n_walls": k, "n_spheres": 0, "kappa_wall": 1e-6}
    for i in range(1, k):  # the other walls: the paper's wall, farther away
        p.update({f"wall{i}_{a}": DEFAULTS[f"wall1_{a}"] for a in ("c_x", "c_y", "c_z", "d")})
    p.update({f"wall{k}_{a}": v for a, v in {**WALL_K, **change}.items()})
    return p


def sphere_params(k, **change):
    p = {"n_spheres": k, "n_walls": 0, "kappa_obs": 1e-5}
    for i in range(1, k):  # the other spheres: farther away, influence regions apart
        p.update({f"sphere{i}_x": 0.0, f"sphere{i}_y": 30.0 + 30.0 * i, f"sphere{i}_z": 0.0,
                  f"sphere{i}_R": 8.0})
    p.update({f"sphere{k}_{a}": v for a, v in {**SPHERE_K, **change}.items()})
    return p


def distance(p, kind, k):
    """START's distance to the k-th wall or sphere as the design tightened it."""
    walls, spheres = cl.geometry(p, DEFAULTS)
    x = np.array([START["p_x"], START["p_y"], START["p_z"]])
    t = tightening(p)
    if kind == "wall":
        c, d = walls[k - 1]
        return c @ x + d - t
    c0, r = spheres[k - 1]
    return np.linalg.norm(x - c0) - r - t


def check_slot(kind, k, comp):
    make = wall_params if kind == "wall" else sphere_params
    change = (WALL_CHANGE if kind == "wall" else SPHERE_CHANGE)[comp]
    a_p, b_p = make(k), make(k, **{comp: change})
    a, b = first(a_p, init=START)[0], first(b_p, init=START)[0]
    code = (10 if kind == "wall" else 20) + k
    assert a["active_constraint"] == b["active_constraint"] == code
    # Gamma_W = (c^T w + d - t)^2 / (c_W^T P_W^-1 c_W), Gamma_obs = (|w - p0| - R - t)^2 / ...
    # (t: the design's tightening) and V_W = 0
    ratio = (distance(b_p, kind, k) / distance(a_p, kind, k)) ** 2
    assert ratio != pytest.approx(1.0)
    assert b["delta_w"] / a["delta_w"] == pytest.approx(ratio, rel=1e-9)


def check_sphere_moves_the_path():
    # the example: move the sphere 3 m towards the side the path takes (x = -3):
    # the straight line now passes off-centre, so the path goes around the other (+x)
    # side; the old path would cut through the moved sphere
    moved = {"sphere1_x": -3.0}
    rows = fly(14.0, controller_params=moved)
    base = baseline_of(14.0)
    s = cl.summary(rows, controller(), for_version(moved))
    assert s["violations"]["obstacle"] == 0 and s["min_obstacle_distance_m"] > 0
    assert cl.summary(base, controller(), for_version(moved))["min_obstacle_distance_m"] < 0

    def abeam(r):
        return cl.col(r, "w_x")[np.argmin(np.abs(cl.col(r, "w_y") - 23.0))]
    assert abeam(base) < -8.0  # paper: abeam the centre on the -x side, outside R
    assert abeam(rows) > -3.0 + 8.0, abeam(rows)  # moved: on the +x side, outside R


CHECKS = {
    "m": check_m, "g": check_g, "kp": check_kp, "kd": check_kd, "hp": check_hp, "hd": check_hd,
    **{j: (lambda j=j: check_inertia(j)) for j in ("J_xx", "J_yy", "J_zz", "J_xy", "J_xz", "J_yz")},
    "T_max": check_T_max, "tau_max": check_tau_max, "dalpha_deg": check_dalpha_deg,
    "epsilon": check_epsilon, "eta": check_eta,
    "kappa_w": check_kappa_w, "kappa_theta": check_kappa_theta, "kappa_tau": check_kappa_tau,
    "kappa_T": check_kappa_T, "kappa_wall": check_kappa_wall, "kappa_obs": check_kappa_obs,
    "dGamma_in": check_dGamma_in, "dGamma_out": check_dGamma_out,
    "eta_w": check_eta_w, "eta_theta": check_eta_theta, "zeta": check_zeta, "delta": check_delta,
    "circulation_a": check_circulation_a, "erg_step": check_erg_step,
    "n_walls": check_n_walls, "n_spheres": check_n_spheres,
    **{f"wall{k}_{c}": (lambda k=k, c=c: check_slot("wall", k, c))
       for k in range(1, 5) for c in ("c_x", "c_y", "c_z", "d")},
    **{f"sphere{k}_{c}": (lambda k=k, c=c: check_slot("sphere", k, c))
       for k in range(1, 5) for c in ("x", "y", "z", "R")},
}


def check_hold_until_measured():
    # the all-zero measured state (no measurement yet): held with 1, an error with 0
    zero = {a: 0.0 for a in cl.STATE}
    s = first({"hold_until_measured": 1}, step=zero)[0]
    assert s["T"] == 0.0 and s["active_constraint"] == 0 and s["w_y"] == 0.0
    with pytest.raises(Exception):
        first({"hold_until_measured": 0}, step=zero)


def check_observer_bandwidth():
    # a plant 10 % heavier than the controller's m: a constant disturbance force that
    # leaves a steady position offset under eq. 10; the disturbance observer's
    # estimate, fed forward, removes it
    kw = {"plant_params": {"m": 2.2}, "reference": (0.0, 0.0, 0.0, 0.0)}
    off = abs(cl.col(fly(10.0, **kw), "p_z")[-1])
    on = abs(cl.col(fly(10.0, controller_params={"observer_bandwidth": 5.0}, **kw), "p_z")[-1])
    assert off > 0.1 and on < 0.01 * off, (off, on)


def check_disturbance_accel_max():
    # the robust margin tightens the walls by its bound b (logDesign report): beyond
    # the wall y <= 3, w rests delta from the tightened wall y <= 3 - b (as check_delta)
    log = design_log({**NEAR_WALL, "disturbance_accel_max": 0.5})
    b = float(re.search(r"tightened by b \[m\]: value = ([0-9.eE+-]+)", log).group(1))
    assert 0.0 < b < 2.0, b
    t = tightening({**NEAR_WALL, "disturbance_accel_max": 0.5})
    assert b < t < b + 0.2, (b, t)  # b and the certificate's sampled excursion
    rows = fly(10.0, controller_params={**NEAR_WALL, "disturbance_accel_max": 0.5})
    assert cl.col(rows, "w_y")[-1] == pytest.approx(3.0 - t - DEFAULTS["delta"], abs=0.01)


#: the ERG tuning of scenarios/paper_trajectory.toml, with the trajectory margins on
TRAJ = {"dsm": 1, "kappa_w": 30.0, "kappa_theta": 2.0, "kappa_tau": 100.0}


def check_dsm():
    # dsm selects the margins: with the same tuning the applied reference moves
    # otherwise under the trajectory margins than under the Lyapunov ones
    lyap = cl.col(fly(8.0, controller_params={**TRAJ, "dsm": 0}), "w_y")
    traj = cl.col(fly(8.0, controller_params=TRAJ), "w_y")
    assert np.max(np.abs(traj - lyap)) > 1.0, (lyap[-1], traj[-1])


def check_horizon_s():
    # the prediction horizon of the trajectory margins reaches the margin: a shorter one
    # changes the applied reference's path
    long = cl.col(fly(8.0, controller_params={**TRAJ, "horizon_s": 3.0}), "w_y")
    short = cl.col(fly(8.0, controller_params={**TRAJ, "horizon_s": 0.2}), "w_y")
    assert np.max(np.abs(long - short)) > 1e-3


def check_kappa_terminal():
    # the terminal margin's kappa scales Delta_w when the terminal condition is the
    # smallest margin: a tiny kappa slows the applied reference
    fast = cl.col(fly(8.0, controller_params={"dsm": 1}), "w_y")[-1]
    slow = cl.col(fly(8.0, controller_params={"dsm": 1, "kappa_terminal": 0.01}), "w_y")[-1]
    assert slow < fast, (fast, slow)


def check_strict():
    # an inner loop barely faster than the outer one (the falsifier's find, README "The
    # falsifier"): the held-reference flights do not settle inside the safe set, so the
    # guarantee table's rows are not covered: logged as warnings with strict = 0, an
    # initialization error with strict = 1
    params = {"kp": 0.9806, "kd": 0.73305, "hp": 19.2662, "hd": 5.8796,
              "dalpha_deg": 36.9, "tau_max": 0.282}
    log = cl.Log()
    samples({**params, "strict": 0}, n=1, log=log, categories=["logDesign"])
    text = "\n".join(m[3] for m in log.messages)
    assert "guarantee: [not_covered] small_gain_theorem1 (lyapunov)" in text, text
    assert "margins: lyapunov" in text
    with pytest.raises(Exception, match="strict = 1"):
        samples({**params, "strict": 1}, n=1)
    # a covered design is accepted with strict = 1
    first({"strict": 1})


def check_rotors_declared():
    # issue 32: told of 30 ms motors (with the paper's fast inner loop) and the verified
    # jump, with rotors_declared = 1 the design declares the rotors: its certificate's
    # flights on the rotor model exceed tau_max, so the torque row is not covered and
    # strict = 1 refuses in exitInitializationMode (it used to initialize without a word
    # and command |tau| up to 0.2235 N m driving RotorPy's Multirotor)
    # (with strict = 0 too: the torque tightening the rotor model measured, 0.98 N m,
    # leaves the start itself unverified, eq. 56)
    params = {"tau_m": 0.03, "dsm": 2, "rotors_declared": 1}
    log = cl.Log()
    with pytest.raises(Exception, match="initial condition violates eq. 56"):
        samples({**params, "strict": 0}, n=1, log=log, categories=["logDesign"])
    text = "\n".join(m[3] for m in log.messages)
    assert "guarantee: [not_covered] torque (trajectory)" in text, text
    assert "guarantee: [proved] rotor_capacity (none)" in text, text
    with pytest.raises(Exception, match="strict = 1|initial condition"):
        samples({**params, "strict": 1}, n=1)
    # the rigid body (rotors_declared = 0, the default): no row about rotors, and the
    # motor lag the importer set is warned of
    log = cl.Log()
    samples({**params, "rotors_declared": 0}, n=1, log=log, categories=["logDesign"])
    text = "\n".join(m[3] for m in log.messages)
    assert "rotor_capacity" not in text, text
    assert "rotors_declared = 0: the design certifies a rigid body" in text, text
    assert "(tau_m)" in text, text
    # ... and strict = 1 refuses that vehicle described but not certified (the
    # reviewer's exact case: tau_m = 0.03, dsm = 2, strict = 1)
    with pytest.raises(Exception, match="strict = 1 and rotors_declared = 0"):
        samples({"tau_m": 0.03, "dsm": 2, "strict": 1}, n=1)


# ------------------------------------------------ rotor level (issue 20, test_rotors.py)

#: the reference at the paper's start: sample 0 commands T = m g, tau = 0 (hover)
AT_START = {"r_x": 0.0, "r_y": 0.0, "r_z": 0.0, "phi": 0.0}


def rotor_sample(params=None, step_inputs=None):
    """The outputs (rotor outputs included) of the controller's first sample, started
    at rest at the paper's start with the reference there, and its warnings."""
    c = cl.Fmu(controller(), "rotor-sample")
    try:
        c.start(for_version(params), AT_START)
        if step_inputs:
            c.set(step_inputs)
        c.do_step(0.0, H)
        out = dict(zip(cl.OUTPUTS, c.get(cl.OUTPUTS)))
        out.update(zip(ROTOR_OUTPUTS, c.get(ROTOR_OUTPUTS)))
        return out, c.log.warnings()
    finally:
        c.close()


def rotor_forces(out, k_f):
    return np.array([k_f * out[f"w_cmd_{i}"] ** 2 for i in range(1, 5)])


def check_k_f():
    # hover: each rotor at sqrt(m g / (4 k_f))
    for k_f in (DEFAULTS["k_f"], 2.0 * DEFAULTS["k_f"]):
        out, _ = rotor_sample({"k_f": k_f})
        assert out["T"] == pytest.approx(M * G, rel=1e-12)
        for i in range(1, 5):
            assert out[f"w_cmd_{i}"] == pytest.approx(math.sqrt(M * G / (4.0 * k_f)), rel=1e-12)


def check_arm_m():
    # a roll torque: the rotor forces produce it through the quad-X of arm_m, so the
    # left-right difference halves when the arm doubles
    k_f, diffs = DEFAULTS["k_f"], []
    for arm in (DEFAULTS["arm_m"], 2.0 * DEFAULTS["arm_m"]):
        out, _ = rotor_sample({"arm_m": arm}, ROLL)
        f = rotor_forces(out, k_f)
        wrench = effectiveness(arm, k_f, DEFAULTS["k_m"]) @ f
        np.testing.assert_allclose(wrench, [out[a] for a in cl.COMMAND], rtol=0, atol=1e-9)
        assert abs(out["tau_x"]) > 1e-3
        diffs.append(f[1] + f[2] - f[0] - f[3])
    assert diffs[0] == pytest.approx(2.0 * diffs[1], rel=1e-9)


def check_k_m():
    # a yaw torque (yaw rate input): the spin pairs' difference is tau_z k_f / k_m
    k_f, diffs = DEFAULTS["k_f"], []
    for k_m in (DEFAULTS["k_m"], 2.0 * DEFAULTS["k_m"]):
        out, _ = rotor_sample({"k_m": k_m}, {"omega_z": 0.01})
        f = rotor_forces(out, k_f)
        diffs.append(f[0] + f[1] - f[2] - f[3])
        assert diffs[-1] == pytest.approx(out["tau_z"] * k_f / k_m, rel=1e-9)
    assert diffs[0] == pytest.approx(2.0 * diffs[1], rel=1e-9)


def check_w_min():
    # idle above the hover speed (565.7 rad/s): every rotor at w_min, thrust left over
    out, warnings = rotor_sample({"w_min": 600.0})
    assert all(out[f"w_cmd_{i}"] == pytest.approx(600.0, rel=1e-12) for i in range(1, 5))
    assert out["unallocated_T"] == pytest.approx(M * G - 4.0 * DEFAULTS["k_f"] * 600.0**2)
    assert any("cannot hover" in w for w in warnings), warnings


def check_w_max():
    # top speed below the hover speed: every rotor at w_max, thrust missing
    out, warnings = rotor_sample({"w_max": 500.0})
    assert all(out[f"w_cmd_{i}"] == pytest.approx(500.0, rel=1e-12) for i in range(1, 5))
    assert out["unallocated_T"] == pytest.approx(M * G - 4.0 * DEFAULTS["k_f"] * 500.0**2)
    assert any("cannot hover" in w for w in warnings), warnings


def check_mixer_priority():
    # a yaw demand beyond the rotors (yaw rate 1 rad/s): yaw last keeps thrust and
    # gives up yaw; clipping each rotor loses thrust balance as well
    yaw_last, _ = rotor_sample({"mixer_priority": 0}, {"omega_z": 1.0})
    clip, _ = rotor_sample({"mixer_priority": 1}, {"omega_z": 1.0})
    assert yaw_last["T"] == clip["T"] and yaw_last["tau_z"] == clip["tau_z"]
    assert abs(yaw_last["unallocated_T"]) < abs(clip["unallocated_T"]), (yaw_last, clip)
    assert abs(yaw_last["unallocated_tau_z"]) > 0.1  # yaw gave way


def rotor_flight(duration, params, **kw):
    return fly_rotors(VERSION["current"], duration, params, **kw)


def detection_time(params, t_fault=0.5, duration=1.5):
    """When rotor 1 at 70 % from t_fault is detected (None: not)."""
    eta = lambda t: np.array([0.7 if t >= t_fault else 1.0, 1.0, 1.0, 1.0])
    rows, rotors, faults, _, _ = rotor_flight(duration, {**NO_DRAG, **params}, eta=eta)
    k = np.nonzero(faults[:, 0])[0]
    return (cl.col(rows, "t")[k[0]] - t_fault if len(k) else None), rotors, faults


def check_health_estimation():
    # rotor 1 at 70 %: detected and estimated with 1, invisible with 0
    t_on, rotors, _ = detection_time({"health_estimation": 1})
    assert t_on is not None and rotors[-1, 4] < 0.85
    t_off, rotors, faults = detection_time({"health_estimation": 0})
    assert t_off is None and np.all(rotors[:, 4:8] == 1.0) and not faults.any()


def check_health_confirm_s():
    # the detection waits confirm_s below the band: 0.2 s longer confirmation, 0.2 s later
    a, _, _ = detection_time({"health_estimation": 1, "health_confirm_s": 0.1})
    b, _, _ = detection_time({"health_estimation": 1, "health_confirm_s": 0.3}, duration=2.0)
    assert b - a == pytest.approx(0.2, abs=0.01), (a, b)


def check_health_memory_s():
    # shorter memory: the estimate follows the fault sooner
    a, _, _ = detection_time({"health_estimation": 1, "health_memory_s": 0.1})
    b, _, _ = detection_time({"health_estimation": 1, "health_memory_s": 0.25})
    assert a < b - 0.05, (a, b)


def healthy_bias(params, duration=3.0, **kw):
    """The largest |1 - rotor_health| of a healthy flight's start."""
    _, rotors, _, _, _ = rotor_flight(duration, {"health_estimation": 1, **params}, **kw)
    return np.abs(1.0 - rotors[:, 4:8]).max()


def check_tau_m():
    # 30 ms motors in the plant: the estimator's motor model must be theirs (the
    # commands change while the paper flight turns and accelerates)
    matched = healthy_bias({**NO_DRAG, "tau_m": 0.03}, plant_tau_m=0.03)
    ideal = healthy_bias({**NO_DRAG, "tau_m": 0.0}, plant_tau_m=0.03)
    assert matched < 1e-6 and ideal > 0.05, (matched, ideal)


def check_k_d():
    # a rotor drag the plant does not have: its yaw damping, modelled while the vehicle
    # turns, biases the estimate of one spin pair
    assert healthy_bias(NO_DRAG) < 1e-6
    assert healthy_bias({**NO_DRAG, "k_d": DEFAULTS["k_d"]}) > 0.03


def check_c_d_z():
    # a frame drag along b3 the plant does not have, while descending: read as thrust
    # the rotors did not deliver
    down = {"reference": (0.0, 0.0, 5.0, 0.0)}
    assert healthy_bias(NO_DRAG, **down) < 1e-6
    assert healthy_bias({**NO_DRAG, "c_d_z": DEFAULTS["c_d_z"]}, **down) > 1e-3


def check_c_d_x():
    # the declared frame drag (rotors_declared = 1): the certificate's flights on the
    # rotor model and the trajectory margins' prediction use it, so the governed path moves
    on = {"dsm": 1, "rotors_declared": 1}
    base = cl.col(fly(8.0, controller_params=on), "w_y")
    other = cl.col(fly(8.0, controller_params={**on, "c_d_x": 0.0}), "w_y")
    assert np.max(np.abs(base - other)) > 0.0


def check_c_d_y():
    on = {"dsm": 1, "rotors_declared": 1}
    base = cl.col(fly(8.0, controller_params=on), "w_y")
    other = cl.col(fly(8.0, controller_params={**on, "c_d_y": 0.0}), "w_y")
    assert np.max(np.abs(base - other)) > 1e-6


for _name in ("k_f", "arm_m", "k_m", "w_min", "w_max", "mixer_priority", "health_estimation",
              "health_confirm_s", "health_memory_s", "tau_m", "k_d", "c_d_z"):
    CHECKS[_name] = globals()[f"check_{_name}"]

CHECKS["strict"] = check_strict
CHECKS["rotors_declared"] = check_rotors_declared
CHECKS["c_d_x"] = check_c_d_x
CHECKS["c_d_y"] = check_c_d_y
CHECKS["dsm"] = check_dsm
CHECKS["horizon_s"] = check_horizon_s
CHECKS["kappa_terminal"] = check_kappa_terminal
CHECKS["hold_until_measured"] = check_hold_until_measured
CHECKS["disturbance_accel_max"] = check_disturbance_accel_max
CHECKS["observer_bandwidth"] = check_observer_bandwidth

#: the FMI 3.0 controller's parameters: the arrays are checked by the slot checks of
#: their elements (the FMI 2.0 scalars wall1_c_x .. sphere4_R are FMI 2.0 only)
ARRAYS = {"wall_c": ("wall", ("c_x", "c_y", "c_z")), "wall_d": ("wall", ("d",)),
          "sphere_center": ("sphere", ("x", "y", "z")), "sphere_R": ("sphere", ("R",))}
CHECKS3 = {
    **{k: f for k, f in CHECKS.items() if not SLOT.match(k)},
    **{a: (lambda kind=kind, comps=comps: [check_slot(kind, k, c) for k in range(1, 5) for c in comps])
       for a, (kind, comps) in ARRAYS.items()},
}
BY_VERSION = {"fmi2": CHECKS, "fmi3": CHECKS3}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_every_parameter_of_the_fmu_has_a_check(version):
    from fmpy import read_model_description

    params = {v.name for v in read_model_description(str(PAIRS[version][0])).modelVariables
              if v.causality in ("parameter", "structuralParameter")}
    assert params == set(BY_VERSION[version])


@pytest.mark.parametrize("version, name", [(v, n) for v, c in BY_VERSION.items() for n in c])
def test_parameter_changes_behaviour(version, name):
    VERSION["current"] = version
    try:
        BY_VERSION[version][name]()
    finally:
        VERSION["current"] = "fmi2"


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_moving_the_sphere_moves_the_path(version):
    VERSION["current"] = version
    try:
        check_sphere_moves_the_path()
    finally:
        VERSION["current"] = "fmi2"
