"""What an importer sees besides stepping: outputs in Initialization Mode, log
categories, the exported symbols and the generated modelDescription/documentation,
for FMI 2.0 and FMI 3.0 (the FMI 3.0 function list: test_fmi3.py)."""

import ctypes
import zipfile

import pytest
from conftest import CONTROLLER, PAIRS, PLANT
from fmpy import read_model_description

import closed_loop as cl


def enter_initialization(f: cl.Fmu):
    if f.fmi3:
        f.slave.enterInitializationMode(startTime=0.0)
    else:
        f.slave.setupExperiment(startTime=0.0)
        f.slave.enterInitializationMode()


def raw_get_real_status(f: cl.Fmu, name: str) -> int:
    """The status of fmi2GetReal / fmi3GetFloat64 on one variable (fmpy raises on
    errors only; a warning is visible in the status)."""
    vr, out = (ctypes.c_uint * 1)(f.vr[name]), (ctypes.c_double * 1)()
    if f.fmi3:
        return f.slave.fmi3GetFloat64(f.slave.component, vr, 1, out, 1)
    return f.slave.fmi2GetReal(f.slave.component, vr, 1, out)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_outputs_read_in_initialization_mode_are_calculated(version):
    c = cl.Fmu(PAIRS[version][0], "init-outputs")
    p = cl.Fmu(PAIRS[version][1], "init-outputs")
    try:
        for f in (c, p):
            enter_initialization(f)
        c.set({"m": 3.0})
        assert c.get(["T"]) == [pytest.approx(3.0 * 9.81)]
        assert c.get_ints([c.vr["active_constraint"]]) == [2]
        p.set({"p0_y": 4.0, "q0_w": 2.0})
        assert p.get(["p_y", "q_w"]) == [4.0, 1.0]  # normalized
        # not calculable yet (start inside the sphere): a warning, the instance stays usable
        c.set({"p_y": 23.0})
        assert raw_get_real_status(c, "T") == 1
        assert "cannot be calculated yet" in c.log.warnings()[-1]
        c.set({"p_y": 0.0})
        c.slave.exitInitializationMode()
        p.slave.exitInitializationMode()
        assert c.get(["T"]) == [pytest.approx(3.0 * 9.81)]
    finally:
        c.close()
        p.close()


def messages(categories, logging_on=False, off=None, version="fmi2"):
    """Messages of one start + step, with loggingOn at instantiation, then
    fmi2SetDebugLogging / fmi3SetDebugLogging(True, categories) and/or (False, off)."""
    log = cl.Log()
    f = cl.Fmu(PAIRS[version][0], "cats", log, logging_on=logging_on)
    if categories is not None:
        f.slave.setDebugLogging(True, categories)
    if off is not None:
        f.slave.setDebugLogging(False, off)
    f.start()
    f.slave.doStep(0.0, 1e-3)
    f.close()
    return log.messages


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_log_categories_filter_debug_messages(version):
    cats = lambda ms: {m[2] for m in ms}
    msgs = lambda *a, **k: messages(*a, **k, version=version)
    everything = cats(msgs([]))  # empty list = all categories
    assert {"logEvents", "logDesign", "logStatusWarning"} <= everything
    assert cats(msgs(None, logging_on=True)) == everything
    assert cats(msgs(["logEvents"])) == {"logEvents", "logStatusWarning"}
    assert cats(msgs(["logDesign"])) == {"logDesign", "logStatusWarning"}
    assert cats(msgs(None, logging_on=True, off=["logDesign"])) == {"logEvents", "logStatusWarning"}
    # logging off: only warnings (and errors), which always reach the importer
    quiet = msgs(None)
    assert cats(quiet) == {"logStatusWarning"}
    assert any("eq37" in m[3] for m in quiet)  # the failing theory condition (SPEC 7 "Open")
    design = [m[3] for m in msgs(["logDesign"]) if m[2] == "logDesign"]
    assert any("theory report" in m for m in design)


@pytest.mark.parametrize("path", [CONTROLLER, PLANT])
def test_all_34_functions_exported_and_documentation_present(path):
    from fmpy import extract
    import shutil
    from pathlib import Path

    md = read_model_description(str(path))
    d = extract(str(path))
    try:
        lib = ctypes.CDLL(str(Path(d) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"))
        names = [
            "GetTypesPlatform", "GetVersion", "SetDebugLogging", "Instantiate", "FreeInstance",
            "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "Terminate",
            "Reset", "GetReal", "GetInteger", "GetBoolean", "GetString", "SetReal", "SetInteger",
            "SetBoolean", "SetString", "GetFMUstate", "SetFMUstate", "FreeFMUstate",
            "SerializedFMUstateSize", "SerializeFMUstate", "DeSerializeFMUstate",
            "GetDirectionalDerivative", "SetRealInputDerivatives", "GetRealOutputDerivatives",
            "DoStep", "CancelStep", "GetStatus", "GetRealStatus", "GetIntegerStatus",
            "GetBooleanStatus", "GetStringStatus",
        ]
        assert len(names) == 34
        missing = [n for n in names if not hasattr(lib, "fmi2" + n)]
        assert missing == []
    finally:
        shutil.rmtree(d, ignore_errors=True)
    with zipfile.ZipFile(path) as z:
        doc = z.read("documentation/index.html").decode()
    assert "How to use it" in doc
    for v in md.modelVariables:  # every variable is in the documentation's table
        assert f"<code>{v.name}</code>" in doc


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_model_description_units_experiment_and_structure(version):
    md = read_model_description(str(PAIRS[version][0]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert float(md.defaultExperiment.stepSize) == 1e-3
    units = {u.name for u in md.unitDefinitions}
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["T"].unit == "N" and "N" in units and by_name["phi"].unit == "rad"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    # sampled controller: outputs depend on no input at the same communication point
    assert all(u.dependencies == [] for u in md.outputs)
    spec = ("T tau_x tau_y tau_z w_x w_y w_z theta delta_w delta_theta alpha_err_deg "
            "active_constraint").split()
    # issue 20's rotor outputs are appended to the Real and the Integer rows (the Reals
    # come first in the XML, so they sit before active_constraint); SPEC section 9's
    # outputs keep their order and value references
    rotor_reals = ([f"w_cmd_{i}" for i in range(1, 5)] + [f"rotor_health_{i}" for i in range(1, 5)]
                   + ["unallocated_T", "unallocated_tau_x", "unallocated_tau_y", "unallocated_tau_z"])
    rotor_ints = [f"rotor_fault_{i}" for i in range(1, 5)]
    assert [v.name for v in outputs] == spec[:-1] + rotor_reals + spec[-1:] + rotor_ints
    vrs = [by_name[n].valueReference for n in spec[:-1]]
    first = 17 if version == "fmi2" else vrs[0]  # FMI 2.0: after the 17 inputs
    assert vrs == list(range(first, first + 11))
