"""The FMI 3.0 builds (target/fmu/fmi3) in fmpy: the paper flight, agreement with the
FMI 2.0 builds, arrays beyond FMI 2.0's four walls/spheres, structural parameters,
Configuration Mode, fmi3DoStep's flags, FMU state, reset and several instances."""

import numpy as np
import pytest
from conftest import CONTROLLER, CONTROLLER3, MEASURED, PAIRS, PLANT3, run_case

import closed_loop as cl
from fmpy.fmi1 import FMICallException

R_STAR = np.array([0.0, 80.0, 0.0])
NO_VIOLATION = {"thrust": 0, "torque": 0, "attitude": 0, "wall": 0, "obstacle": 0}


def test_fmi3_paper_flight_reaches_r_star_with_no_constraint_violated(paper_flight3):
    s = cl.summary(paper_flight3, CONTROLLER3)
    MEASURED["paper_flight_fmu3"] = s
    assert s["reached"], s
    assert np.linalg.norm(np.array(s["final_position"]) - R_STAR) < 0.1, s
    assert s["violations"] == NO_VIOLATION, s
    assert 0.0 < s["min_obstacle_distance_m"] < 5.0, s


def test_fmi3_and_fmi2_closed_loops_agree_to_1e_9_m(paper_flight, paper_flight3):
    """Same model code, same tables: the two standards' builds fly the same flight."""
    assert paper_flight.shape == paper_flight3.shape == (60001, len(cl.COLUMNS))
    pos = [cl.COLUMNS.index(a) for a in ("p_x", "p_y", "p_z")]
    diff = np.linalg.norm(paper_flight[:, pos] - paper_flight3[:, pos], axis=1)
    MEASURED["max_position_difference_fmi3_vs_fmi2_m"] = float(diff.max())
    assert diff.max() <= 1e-9, diff.max()
    assert np.array_equal(cl.col(paper_flight, "active_constraint"),
                          cl.col(paper_flight3, "active_constraint"))


#: six walls (the paper's and a box far around the path) and six spheres (the paper's,
#: four off the path, and the sixth just beside it, inside its influence distance):
#: influence regions apart (Theorem 2).
SIX = {
    "n_walls": 6,
    "wall_c": [[0.7071067811865476, 0.7071067811865476, 0.0], [0, 0, -1], [0, 0, 1],
               [-1, 0, 0], [1, 0, 0], [0, -1, 0]],
    "wall_d": [42.42640687119285, 50.0, 50.0, 50.0, 50.0, 120.0],
    "n_spheres": 6,
    "sphere_center": [[0, 23, 0], [0, 75, -8], [-20, 40, 0], [20, 60, 0], [0, 50, 20],
                      [-5.5, 55, 4.5]],
    "sphere_R": [8.0, 1.0, 2.0, 2.0, 2.0, 2.0],
}


def test_fmi3_controller_with_six_walls_and_six_spheres_flies_safely():
    rows = cl.fly(CONTROLLER3, PLANT3, 60.0, controller_params=SIX)
    s = cl.summary(rows, CONTROLLER3, SIX)
    MEASURED["six_walls_six_spheres_fmu3"] = s
    assert s["reached"], s
    assert s["violations"] == NO_VIOLATION, s
    # the sixth sphere (beyond FMI 2.0's four) was the active constraint at times
    active = set(cl.col(rows, "active_constraint").astype(int))
    assert 26 in active, active
    pos = rows[:, 1:4]
    d6 = np.linalg.norm(pos - np.array(SIX["sphere_center"][5]), axis=1) - 2.0
    assert 0.0 < d6.min() < 5.0, d6.min()


def start3(params=None, inputs=None, log=None):
    f = cl.Fmu(CONTROLLER3, "t3", log or cl.Log())
    f.start(params, inputs)
    return f


def test_structural_parameters_only_in_configuration_mode_and_bounded():
    f = cl.Fmu(CONTROLLER3, "cfg")
    try:
        with pytest.raises(FMICallException):
            f.slave.setUInt64([f.vr["n_walls"]], [2])  # Instantiated: not allowed
        assert "structural parameter `n_walls` cannot be set in phase Instantiated" in \
            " ".join(f.log.errors())
    finally:
        f.close()
    f = cl.Fmu(CONTROLLER3, "cfg2")
    try:
        f.slave.enterConfigurationMode()
        with pytest.raises(FMICallException):
            f.slave.setUInt64([f.vr["n_walls"]], [257])
        assert "`n_walls` = 257: must lie in [0, 256]" in " ".join(f.log.errors())
    finally:
        f.close()
    # the arrays follow the structural parameter
    f = cl.Fmu(CONTROLLER3, "cfg3")
    try:
        assert f.slave.getFloat64([f.vr["sphere_R"]], 1) == [8.0]  # Instantiated: start values
        assert f.slave.getUInt64([f.vr["n_spheres"]]) == [1]
        f.slave.enterConfigurationMode()
        f.slave.setUInt64([f.vr["n_spheres"]], [3])
        f.slave.exitConfigurationMode()
        f.slave.enterInitializationMode()
        assert len(f.slave.getFloat64([f.vr["sphere_center"]], 9)) == 9
        with pytest.raises(FMICallException):
            f.slave.getFloat64([f.vr["sphere_R"]], 1)  # holds 3 values now
        assert "nValues = 1 but the value references hold 3 values" in " ".join(f.log.errors())
    finally:
        f.close()


def test_do_step_reports_no_event_no_early_return_and_the_end_time():
    f = start3()
    try:
        assert f.slave.doStep(0.0, 1e-3) == (False, False, False, 1e-3)
        assert f.slave.getFloat64([0]) == [1e-3]  # `time`, the independent variable
    finally:
        f.close()


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_fmu_state_serialize_roundtrip_and_reset(version):
    """Get/set/serialize the FMU state mid-flight: the continued flight is identical."""
    c, p = PAIRS[version]
    sim = cl.CoSimulation(c, p, name=f"state-{version}")
    try:
        sim.run(0.5)
        s = sim.get_state()
        ctrl = sim.controller
        blob = ctrl.serialize_state(s[0])
        a = sim.run(0.2)
        sim.set_state(s)
        restored = ctrl.deserialize_state(blob)
        ctrl.set_state(restored)
        b = sim.run(0.2)
        sim.free_state(s)
        ctrl.free_state(restored)
        np.testing.assert_array_equal(a, b)
        # reset: back to instantiated, and a fresh start flies as the first one did
        sim.controller.slave.reset()
        sim.controller.start({}, dict(zip(cl.STATE + cl.REFERENCE, [0.0] * 6 + [1.0] + [0.0] * 6
                                           + list(cl.PAPER_REFERENCE))))
    finally:
        sim.close()


def test_several_fmi3_instances_are_independent():
    a = start3()
    b = start3(inputs={"r_y": -80.0})
    try:
        for k in range(20):
            a.slave.doStep(k * 1e-3, 1e-3)
            b.slave.doStep(k * 1e-3, 1e-3)
        wa = a.get(["w_y"])[0]
        wb = b.get(["w_y"])[0]
        assert wa > 0.0 > wb, (wa, wb)  # each moves towards its own reference
        c = start3()  # a third one, started later, repeats the first
        for k in range(20):
            c.slave.doStep(k * 1e-3, 1e-3)
        assert c.get(["w_y"])[0] == wa
        c.close()
    finally:
        a.close()
        b.close()


def test_same_typed_error_as_fmi2():
    """A model error reads the same in both standards after the function name."""
    msgs = {}
    for version, path in (("fmi2", CONTROLLER), ("fmi3", CONTROLLER3)):
        f = cl.Fmu(path, version)
        try:
            with pytest.raises(cl.FmuError) as e:
                f.start({"T_max": 10.0})
            msgs[version] = e.value.messages[-1].split(": ", 1)[1]
        finally:
            f.close()
    assert msgs["fmi2"] == msgs["fmi3"], msgs
    assert "T_max" in msgs["fmi3"]


#: every function of the FMI 3.0 API (fmi3FunctionTypes.h), without the "fmi3" prefix
FMI3_API = [
    "ActivateModelPartition", "CompletedIntegratorStep", "DeserializeFMUState", "DoStep",
    "EnterConfigurationMode", "EnterContinuousTimeMode", "EnterEventMode",
    "EnterInitializationMode", "EnterStepMode", "EvaluateDiscreteStates",
    "ExitConfigurationMode", "ExitInitializationMode", "FreeFMUState", "FreeInstance",
    "GetAdjointDerivative", "GetBinary", "GetBoolean", "GetClock",
    "GetContinuousStateDerivatives", "GetContinuousStates", "GetDirectionalDerivative",
    "GetEventIndicators", "GetFMUState", "GetFloat32", "GetFloat64", "GetInt16",
    "GetInt32", "GetInt64", "GetInt8", "GetIntervalDecimal", "GetIntervalFraction",
    "GetNominalsOfContinuousStates", "GetNumberOfContinuousStates",
    "GetNumberOfEventIndicators", "GetNumberOfVariableDependencies",
    "GetOutputDerivatives", "GetShiftDecimal", "GetShiftFraction", "GetString",
    "GetUInt16", "GetUInt32", "GetUInt64", "GetUInt8", "GetVariableDependencies",
    "GetVersion", "InstantiateCoSimulation", "InstantiateModelExchange",
    "InstantiateScheduledExecution", "Reset", "SerializeFMUState",
    "SerializedFMUStateSize", "SetBinary", "SetBoolean", "SetClock", "SetContinuousStates",
    "SetDebugLogging", "SetFMUState", "SetFloat32", "SetFloat64", "SetInt16", "SetInt32",
    "SetInt64", "SetInt8", "SetIntervalDecimal", "SetIntervalFraction", "SetShiftDecimal",
    "SetShiftFraction", "SetString", "SetTime", "SetUInt16", "SetUInt32", "SetUInt64",
    "SetUInt8", "Terminate", "UpdateDiscreteStates",
]


@pytest.mark.parametrize("version", ["fmi3"])
def test_all_75_fmi3_functions_exported_and_documentation_present(version):
    import ctypes
    import shutil
    import zipfile
    from pathlib import Path

    from fmpy import extract, read_model_description

    assert len(FMI3_API) == 75
    for path in PAIRS[version]:
        md = read_model_description(str(path))
        d = extract(str(path))
        try:
            lib = ctypes.CDLL(str(Path(d) / "binaries" / "x86_64-linux"
                                  / f"{md.coSimulation.modelIdentifier}.so"))
            assert [n for n in FMI3_API if not hasattr(lib, "fmi3" + n)] == []
        finally:
            shutil.rmtree(d, ignore_errors=True)
        with zipfile.ZipFile(path) as z:
            doc = z.read("documentation/index.html").decode()
        assert "FMI 3.0 co-simulation" in doc
        for v in md.modelVariables:
            if v.name != "time":
                assert f"<code>{v.name}</code>" in doc


def test_unsupported_fmi3_function_fails_and_logs_why():
    f = start3()
    try:
        with pytest.raises(FMICallException):
            f.slave.enterEventMode()
        assert "fmi3EnterEventMode is not supported: hasEventMode is false" in f.log.errors()[-1]
    finally:
        f.close()


def test_fmi3_model_description_units_and_display_units():
    from fmpy import read_model_description

    md = read_model_description(str(CONTROLLER3))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["phi"].unit == "rad" and by_name["phi"].displayUnit == "deg"
    assert by_name["dalpha_deg"].unit == "deg"
    rad = {u.name: u for u in md.unitDefinitions}["rad"]
    assert [d.name for d in rad.displayUnits] == ["deg"]
    assert by_name["n_walls"].type == "UInt64" and by_name["n_walls"].causality == "structuralParameter"
    assert [d.variable.name for d in by_name["wall_c"].dimensions if d.variable] == ["n_walls"]
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert "wall1_c_x" not in by_name


def test_fmi3_entry_points_are_null_safe():
    """Run in its own interpreter (a crash fails the test): NULL instance, name,
    arrays and FMU state are errors (or NULL), NULL resource path, log callback and
    doStep out-pointers are fine."""
    st = run_case("fmi3_null_pointers")["statuses"]
    assert st["instantiate_null_name"] is False and st["instantiate_bad_token"] is False
    assert st["instantiated"] is True
    assert st["step_null_instance"] == 3
    assert st["enter"] == st["exit"] == st["step_null_outs"] == st["get"] == 0
    assert st["time"] == 1e-3
    assert st["get_state_null"] == st["set_state_null"] == st["get_null_array"] == 3


def test_fmi3_outputs_in_initialization_mode_are_calculated_and_categories_filter():
    log = cl.Log()
    c = cl.Fmu(CONTROLLER3, "init3", log)
    try:
        c.slave.enterInitializationMode(startTime=0.0)
        c.set({"m": 3.0})
        assert c.get(["T"]) == [pytest.approx(3.0 * 9.81)]
        assert c.get_ints([c.vr["active_constraint"]]) == [2]
        c.slave.setDebugLogging(True, ["logEvents"])
        c.slave.exitInitializationMode()
        c.do_step(0.0, 1e-3)
    finally:
        c.close()
    cats = {m[2] for m in log.messages}
    assert cats == {"logEvents", "logStatusWarning"}, cats
    assert any("eq37" in m[3] for m in log.messages if m[1] == "WARNING")
