"""Bad input gives fmi2Error / fmi3Error and a log message that says why, never a
crash, in the FMI 2.0 and the FMI 3.0 build (the same messages after the function
name). Each case runs in a fresh interpreter (cases.py): a segfault or abort fails
the test."""

import pytest
from conftest import run_case

# case -> a pattern the first error message must contain
CASES = {
    "nan_input": r"fmi2SetReal: `p_x` = NaN: must be finite",
    "infinite_input": r"fmi2SetReal: `v_y` = inf: must be finite",
    "plant_nan_input": r"fmi2SetReal: `T` = NaN: must be finite",
    "plant_infinite_input": r"fmi2SetReal: `tau_z` = -inf: must be finite",
    "nan_parameter": r"`kp` = NaN: must be finite",
    "zero_quaternion_input": r"fmi2DoStep .*attitude input .* non-zero quaternion",
    "T_max_equal_to_m_g": r"fmi2ExitInitializationMode: .*`T_max` = 19.62: T_max must exceed m g",
    "T_max_below_m_g": r"`T_max` = 39.24: T_max must exceed m g",
    "J_not_positive_definite": r"`J`.*J must be positive definite",
    "J_negative": r"`J`.*J must be positive definite",
    "plant_J_not_positive_definite": r"`J`.*J must be positive definite",
    "start_inside_a_sphere": r"initial condition violates eq. 56: margin `Delta_obs1",
    "start_beyond_a_wall": r"initial condition violates eq. 56: margin `Delta_wall1",
    "do_step_before_initialization": r"fmi2DoStep: illegal call sequence: .* phase Instantiated",
    "do_step_in_initialization_mode": r"fmi2DoStep: illegal call sequence: .* phase InitializationMode",
    "set_after_terminate": r"fmi2SetReal: illegal call sequence: .* phase Terminated",
    "exit_initialization_twice": r"fmi2ExitInitializationMode: illegal call sequence",
    "parameter_set_in_step_mode": r"the parameter `kp` cannot be set in phase StepComplete",
    "output_set": r"`T` is an output and cannot be set",
    "do_step_at_the_wrong_time": r"currentCommunicationPoint = 0.5 but the FMU is at t = 0.001",
    "do_step_negative_size": r"communicationStepSize = -0.001 must be finite and > 0",
    "unknown_value_reference": r"unknown value reference 100000",
    "unsupported_function": r"fmi2GetRealOutputDerivatives is not supported",
    "unknown_log_category": r"unknown log category `logNoSuchThing`",
}


def pattern(p: str, version: str) -> str:
    """The FMI 3.0 spelling of an FMI 2.0 pattern (function and phase names)."""
    if version == "fmi2":
        return p
    for a, b in (("fmi2SetReal", "fmi3SetFloat64"), ("fmi2GetRealOutputDerivatives",
                 "fmi3GetOutputDerivatives"), ("StepComplete", "StepMode"), ("fmi2", "fmi3")):
        p = p.replace(a, b)
    return p


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_an_error_with_a_message(name, version):
    import re

    r = run_case(name, version=version)
    assert r["status"] == 3, r  # fmi2Error, not fmi2Fatal, not OK
    assert r["errors"], f"no log message: {r}"
    assert re.search(pattern(CASES[name], version), r["errors"][0]), r["errors"]
    assert r["readable"], "the instance must stay inspectable after an error"
    if "step_after_error" in r:  # the Error state is kept until reset
        assert r["step_after_error"] == 3


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_reset_leaves_the_error_state_and_flies_as_new(version):
    r = run_case("reset_after_error", version=version)
    assert r["status"] == 3 and r["same_as_fresh"], r


@pytest.mark.parametrize("which", ["controller", "plant"])
def test_null_resource_location_and_null_memory_callbacks(which):
    r = run_case(f"null_resource_and_memory_callbacks_{which}")
    assert r["instantiated"], r
    st = r["statuses"]
    assert all(st[k] == 0 for k in st if k != "null_array"), st
    assert st["null_array"] == 3 and "a NULL array" in r["errors"][0], r
    if which == "controller":
        assert r["outputs"]["T"] == pytest.approx(2.0 * 9.81)  # hover at sample 0
    else:
        assert r["outputs"]["p_z"] == pytest.approx(0.0, abs=1e-9)  # hover input T = m g


def test_null_callback_struct():
    r = run_case("null_callback_struct")
    st = r["statuses"]
    assert r["instantiated"] and all(st[k] == 0 for k in st if k != "null_array"), r
    assert st["null_array"] == 3 and r["errors"] == []  # nothing to log to, still no crash
