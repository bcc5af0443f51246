"""Every parameter of the plant FMU (SPEC section 9: m, J_*, g, the initial state,
the RK4 step) set through fmpy changes the motion as eq. 2 says, in the FMI 2.0 and
the FMI 3.0 build."""

import math

import numpy as np
import pytest
from conftest import PAIRS, PLANT

import closed_loop as cl

DEF = cl.start_values(PLANT)
#: the plant FMU the checks run (set per test: FMI 2.0 or FMI 3.0)
UNDER_TEST = [PLANT]


def run(params=None, inputs=None, duration=1.0, h=1e-3):
    """The state after `duration` s with the inputs held, and the initial state."""
    p = cl.Fmu(UNDER_TEST[0], "plant-params")
    try:
        p.start(params, inputs)
        x0 = dict(zip(cl.STATE, p.get(cl.STATE)))
        n = round(duration / h)
        for k in range(n):
            p.do_step(k * h, h)
        return dict(zip(cl.STATE, p.get(cl.STATE))), x0
    finally:
        p.close()


def check_m():
    # z down: m p_z'' = m g - T  ->  p_z(1) = (g - T/m) / 2
    for m in (2.0, 4.0):
        x, _ = run({"m": m}, {"T": 10.0})
        assert x["p_z"] == pytest.approx((9.81 - 10.0 / m) / 2, rel=1e-9)


def check_g():
    for g in (9.81, 3.71):
        x, _ = run({"g": g}, {"T": 0.0})
        assert x["p_z"] == pytest.approx(g / 2, rel=1e-9)


def check_principal(name):
    axis = {"J_xx": "x", "J_yy": "y", "J_zz": "z"}[name]
    for j in (DEF[name], 2 * DEF[name]):
        x, _ = run({name: j}, {"T": 19.62, f"tau_{axis}": 1e-3}, duration=0.1)
        assert x[f"omega_{axis}"] == pytest.approx(1e-3 / j * 0.1, rel=1e-9)


def check_product(name):
    # J omega' = tau - omega x J omega: for a short time omega = J^-1 tau t
    a, b = {"J_xy": (0, 1), "J_xz": (0, 2), "J_yz": (1, 2)}[name]
    J = np.diag([DEF["J_xx"], DEF["J_yy"], DEF["J_zz"]])
    J[a, b] = J[b, a] = 0.002
    tau = np.zeros(3)
    tau[a] = 1e-3
    x, _ = run({name: 0.002}, {"T": 19.62, **{f"tau_{c}": v for c, v in zip("xyz", tau)}},
               duration=0.01)
    omega = np.array([x["omega_x"], x["omega_y"], x["omega_z"]])
    np.testing.assert_allclose(omega, np.linalg.solve(J, tau) * 0.01, rtol=1e-4, atol=1e-8)
    assert abs(omega[b]) > 1e-4  # coupling through the product of inertia


def check_initial(name):
    value = {"q0_w": 0.5, "q0_x": 0.5, "q0_y": 0.5, "q0_z": 0.5}.get(name, 0.7)
    params = {name: value}
    if name.startswith("q0_"):  # a rotation of 90 deg about the axis (or about z for q0_w)
        params = {"q0_w": 0.5, {"q0_w": "q0_z"}.get(name, name): 0.5}
    x, x0 = run(params, {"T": 19.62}, duration=0.1)
    out = name.replace("0_", "_")
    if name.startswith("q0_"):
        qn = math.sqrt(sum(params.get(f"q0_{c}", 0.0) ** 2 for c in "wxyz"))
        assert x0[out] == pytest.approx(params[name] / qn, rel=1e-12)
        # not the identity attitude any more
        assert x0["q_w"] < 1.0
    else:
        assert x0[out] == value
    if name.startswith("v0_"):  # hover thrust, level: uniform motion p = v0 t
        assert x[name.replace("v0_", "p_")] == pytest.approx(0.07, rel=1e-9)
    if name.startswith("omega0_"):  # spinning: the attitude moves
        assert x["q_w"] < 1.0


def check_step():
    spin = {"omega0_x": 1.0, "omega0_y": 2.0, "omega0_z": 3.0}
    coarse, _ = run({**spin, "step": 0.5}, {"T": 19.62}, duration=1.0, h=1.0)
    fine, _ = run({**spin, "step": 1e-3}, {"T": 19.62}, duration=1.0, h=1.0)
    finer, _ = run({**spin, "step": 5e-4}, {"T": 19.62}, duration=1.0, h=1.0)
    d = lambda a, b: max(abs(a[k] - b[k]) for k in cl.STATE)
    assert d(coarse, fine) > 1e-4 and d(fine, finer) < 1e-9


CHECKS = {
    "m": check_m, "g": check_g, "step": check_step,
    **{j: (lambda j=j: check_principal(j)) for j in ("J_xx", "J_yy", "J_zz")},
    **{j: (lambda j=j: check_product(j)) for j in ("J_xy", "J_xz", "J_yz")},
    **{f"{s}0_{c}": (lambda n=f"{s}0_{c}": check_initial(n))
       for s, cs in (("p", "xyz"), ("v", "xyz"), ("q", "wxyz"), ("omega", "xyz")) for c in cs},
}


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_every_plant_parameter_has_a_check(version):
    from fmpy import read_model_description

    params = {v.name for v in read_model_description(str(PAIRS[version][1])).modelVariables
              if v.causality == "parameter"}
    assert params == set(CHECKS)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("name", list(CHECKS))
def test_plant_parameter_changes_the_motion(name, version):
    UNDER_TEST[0] = PAIRS[version][1]
    try:
        CHECKS[name]()
    finally:
        UNDER_TEST[0] = PLANT
