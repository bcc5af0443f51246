"""What an importer sees besides stepping: outputs in Initialization Mode, log
categories, the exported symbols and the generated modelDescription/documentation."""

import ctypes
import zipfile

import pytest
from conftest import CONTROLLER, PLANT
from fmpy import read_model_description

import closed_loop as cl


def test_outputs_read_in_initialization_mode_are_calculated():
    c = cl.Fmu(CONTROLLER, "init-outputs")
    p = cl.Fmu(PLANT, "init-outputs")
    try:
        for f in (c, p):
            f.slave.setupExperiment(startTime=0.0)
            f.slave.enterInitializationMode()
        c.set({"m": 3.0})
        assert c.get(["T"]) == [pytest.approx(3.0 * 9.81)]
        assert c.slave.getInteger([c.vr["active_constraint"]]) == [2]
        p.set({"p0_y": 4.0, "q0_w": 2.0})
        assert p.get(["p_y", "q_w"]) == [4.0, 1.0]  # normalized
        # not calculable yet (start inside the sphere): a warning, the instance stays usable
        c.set({"p_y": 23.0})
        st = c.slave.fmi2GetReal(c.slave.component, (ctypes.c_uint * 1)(c.vr["T"]), 1,
                                 (ctypes.c_double * 1)())
        assert st == 1 and "cannot be calculated yet" in c.log.warnings()[-1]
        c.set({"p_y": 0.0})
        c.slave.exitInitializationMode()
        p.slave.exitInitializationMode()
        assert c.get(["T"]) == [pytest.approx(3.0 * 9.81)]
    finally:
        c.close()
        p.close()


def messages(categories, logging_on=False, off=None):
    """Messages of one start + step, with loggingOn at instantiation, then
    fmi2SetDebugLogging(True, categories) and/or (False, off)."""
    log = cl.Log()
    f = cl.Fmu(CONTROLLER, "cats", log, logging_on=logging_on)
    if categories is not None:
        f.slave.setDebugLogging(True, categories)
    if off is not None:
        f.slave.setDebugLogging(False, off)
    f.start()
    f.slave.doStep(0.0, 1e-3)
    f.close()
    return log.messages


def test_log_categories_filter_debug_messages():
    cats = lambda ms: {m[2] for m in ms}
    everything = cats(messages([]))  # empty list = all categories
    assert {"logEvents", "logDesign", "logStatusWarning"} <= everything
    assert cats(messages(None, logging_on=True)) == everything
    assert cats(messages(["logEvents"])) == {"logEvents", "logStatusWarning"}
    assert cats(messages(["logDesign"])) == {"logDesign", "logStatusWarning"}
    assert cats(messages(None, logging_on=True, off=["logDesign"])) == {"logEvents", "logStatusWarning"}
    # logging off: only warnings (and errors), which always reach the importer
    quiet = messages(None)
    assert cats(quiet) == {"logStatusWarning"}
    assert any("eq37" in m[3] for m in quiet)  # the failing theory condition (SPEC 7 "Open")
    design = [m[3] for m in messages(["logDesign"]) if m[2] == "logDesign"]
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


def test_model_description_units_experiment_and_structure():
    md = read_model_description(str(CONTROLLER))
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
    assert [v.name for v in outputs] == spec
