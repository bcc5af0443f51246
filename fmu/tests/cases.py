"""Bad-input and NULL-pointer cases, each run in its own interpreter by the tests
(`python cases.py NAME CONTROLLER.fmu PLANT.fmu`): a crash fails the test instead of
killing pytest. Prints one JSON line: the status of the failing call, the FMU's
error messages, and whether the instance could still be inspected and freed."""

from __future__ import annotations

import atexit
import ctypes
import shutil
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import closed_loop as cl  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402

CONTROLLER, PLANT = sys.argv[2], sys.argv[3]


def attempt(f) -> int:
    """Status of the call `f` (0 if it succeeded)."""
    try:
        f()
        return 0
    except FMICallException as e:
        return e.status
    except cl.FmuError as e:
        return e.status


def report(fmu: cl.Fmu, status: int, **extra) -> dict:
    # the instance survives the error: outputs can be read, and it can be freed
    try:
        fmu.get_reals([fmu.vr["p_x"]])
        readable = True
    except FMICallException:
        readable = False
    fmu.close()
    return {"status": status, "errors": fmu.log.errors(), "readable": readable, **extra}


def started(path=CONTROLLER, params=None, inputs=None):
    f = cl.Fmu(path, "case")
    st = attempt(lambda: f.start(params, inputs))
    return f, st


def init_error(path, params=None, inputs=None):
    f, st = started(path, params, inputs)
    return report(f, st)


def step_error(path, inputs, params=None):
    f, st = started(path, params)
    assert st == 0, f.log.errors()
    st = attempt(lambda: f.set(inputs))
    after = attempt(lambda: f.slave.doStep(0.0, 1e-3))  # the instance is in Error now
    return report(f, st, step_after_error=after)


CASES = {}


def case(f):
    CASES[f.__name__] = f
    return f


@case
def nan_input():
    return step_error(CONTROLLER, {"p_x": math.nan})


@case
def infinite_input():
    return step_error(CONTROLLER, {"v_y": math.inf})


@case
def plant_nan_input():
    return step_error(PLANT, {"T": math.nan})


@case
def plant_infinite_input():
    return step_error(PLANT, {"tau_z": -math.inf})


@case
def nan_parameter():
    return init_error(CONTROLLER, {"kp": math.nan})


@case
def zero_quaternion_input():
    f, st = started()
    f.set({"q_w": 0.0, "q_x": 0.0, "q_y": 0.0, "q_z": 0.0})
    st = attempt(lambda: f.slave.doStep(0.0, 1e-3))
    return report(f, st)


@case
def T_max_equal_to_m_g():
    return init_error(CONTROLLER, {"T_max": 2.0 * 9.81})


@case
def T_max_below_m_g():
    return init_error(CONTROLLER, {"m": 4.5, "T_max": 39.24})


@case
def J_not_positive_definite():
    return init_error(CONTROLLER, {"J_xy": 0.01})  # |J_xy| > sqrt(J_xx J_yy)


@case
def J_negative():
    return init_error(CONTROLLER, {"J_zz": -0.0164})


@case
def plant_J_not_positive_definite():
    return init_error(PLANT, {"J_yz": 0.05})


@case
def start_inside_a_sphere():
    return init_error(CONTROLLER, inputs={"p_y": 20.0})


@case
def start_beyond_a_wall():
    fmi3 = read_model_description(CONTROLLER).fmiVersion.startswith("3")
    wall = {"wall_d": [-1.0]} if fmi3 else {"wall1_d": -1.0}  # the array / its scalar view
    return init_error(CONTROLLER, {**wall, "n_spheres": 0})  # c^T p + d < 0 at p = 0


@case
def do_step_before_initialization():
    f = cl.Fmu(CONTROLLER, "case")
    st = attempt(lambda: f.slave.doStep(0.0, 1e-3))
    return report(f, st)


def enter_initialization_mode(f: cl.Fmu):
    if f.fmi3:
        f.slave.enterInitializationMode(startTime=0.0)
    else:
        f.slave.setupExperiment(startTime=0.0)
        f.slave.enterInitializationMode()


@case
def do_step_in_initialization_mode():
    f = cl.Fmu(CONTROLLER, "case")
    enter_initialization_mode(f)
    st = attempt(lambda: f.slave.doStep(0.0, 1e-3))
    return report(f, st)


@case
def set_after_terminate():
    f, st = started()
    f.slave.doStep(0.0, 1e-3)
    f.slave.terminate()
    st = attempt(lambda: f.set({"p_x": 1.0}))
    return report(f, st)


@case
def exit_initialization_twice():
    f, st = started()
    st = attempt(lambda: f.slave.exitInitializationMode())
    return report(f, st)


@case
def parameter_set_in_step_mode():
    f, st = started()
    st = attempt(lambda: f.set({"kp": 2.0}))
    return report(f, st)


@case
def output_set():
    f, st = started()
    st = attempt(lambda: f.set({"T": 2.0}))
    return report(f, st)


@case
def do_step_at_the_wrong_time():
    f, st = started()
    f.slave.doStep(0.0, 1e-3)
    st = attempt(lambda: f.slave.doStep(0.5, 1e-3))
    return report(f, st)


@case
def do_step_negative_size():
    f, st = started(PLANT)
    st = attempt(lambda: f.slave.doStep(0.0, -1e-3))
    return report(f, st)


@case
def unknown_value_reference():
    f, st = started()
    st = attempt(lambda: f.get_reals([100000]))
    return report(f, st)


@case
def unsupported_function():
    f, st = started()
    if f.fmi3:
        st = attempt(lambda: f.slave.getOutputDerivatives([f.vr["T"]], [1]))
    else:
        st = attempt(lambda: f.slave.getRealOutputDerivatives([0], [1]))
    return report(f, st)


@case
def unknown_log_category():
    f = cl.Fmu(CONTROLLER, "case")
    st = attempt(lambda: f.slave.setDebugLogging(True, ["logNoSuchThing"]))
    return report(f, st)


@case
def reset_after_error():
    """fmi2Reset leaves the Error state: the instance flies again exactly as new."""
    f, st = started(CONTROLLER, {"T_max": 1.0})
    assert st == 3
    f.slave.reset()
    f.start()
    f.slave.doStep(0.0, 1e-3)
    again = f.get(cl.OUTPUTS)
    g, _ = started()
    g.slave.doStep(0.0, 1e-3)
    fresh = g.get(cl.OUTPUTS)
    g.close()
    return report(f, st, same_as_fresh=again == fresh)


# ------------------------------------------------------------------ raw ctypes

class Callbacks(ctypes.Structure):
    _fields_ = [("logger", ctypes.c_void_p), ("allocateMemory", ctypes.c_void_p),
                ("freeMemory", ctypes.c_void_p), ("stepFinished", ctypes.c_void_p),
                ("componentEnvironment", ctypes.c_void_p)]


LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                          ctypes.c_char_p, ctypes.c_char_p)


def raw(path, callbacks_null=False):
    """Instantiate through ctypes with fmuResourceLocation = NULL and NULL
    allocateMemory/freeMemory (or no callback struct at all), then run
    setup/init/step/get/state/terminate/free and one error."""
    md = read_model_description(path)
    unzipped = extract(path)
    atexit.register(shutil.rmtree, unzipped, True)
    so = Path(unzipped) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    lib = ctypes.CDLL(str(so))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    for fn in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
               "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2Terminate", "fmi2GetFMUstate",
               "fmi2FreeFMUstate"):
        getattr(lib, fn).restype = ctypes.c_int
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double,
                                        ctypes.c_double, ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    for fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate"):
        getattr(lib, fn).argtypes = [ctypes.c_void_p]
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    lib.fmi2SetReal.argtypes = lib.fmi2GetReal.argtypes
    lib.fmi2GetFMUstate.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_void_p)]
    lib.fmi2FreeFMUstate.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_void_p)]
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance.restype = None
    messages = []

    def log(env, name, status, cat, msg):
        messages.append((status, msg.decode()))

    keep = LOGGER(log)
    cb = Callbacks()
    cb.logger = ctypes.cast(keep, ctypes.c_void_p)  # allocateMemory, freeMemory: NULL
    cbp = None if callbacks_null else ctypes.byref(cb)
    c = lib.fmi2Instantiate(b"raw", 1, md.guid.encode(), None, cbp, 0, 0)
    statuses = {}
    if not c:
        return {"instantiated": False}
    statuses["setup"] = lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    statuses["enter"] = lib.fmi2EnterInitializationMode(c)
    statuses["exit"] = lib.fmi2ExitInitializationMode(c)
    out = (ctypes.c_double * 4)()
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"][:4]
    vr = (ctypes.c_uint * 4)(*[v.valueReference for v in outputs])
    statuses["step"] = lib.fmi2DoStep(c, 0.0, 1e-3, 1)
    statuses["get"] = lib.fmi2GetReal(c, vr, 4, out)
    s = ctypes.c_void_p()
    statuses["get_state"] = lib.fmi2GetFMUstate(c, ctypes.byref(s))
    statuses["free_state"] = lib.fmi2FreeFMUstate(c, ctypes.byref(s))
    statuses["null_array"] = lib.fmi2GetReal(c, None, 4, out)  # an error, logged
    lib.fmi2FreeInstance(c)
    return {"instantiated": True, "statuses": statuses, "outputs": dict(zip([v.name for v in outputs], out)),
            "errors": [m for st, m in messages if st >= 3]}


@case
def null_resource_and_memory_callbacks_controller():
    return raw(CONTROLLER)


@case
def null_resource_and_memory_callbacks_plant():
    return raw(PLANT)


@case
def null_callback_struct():
    return raw(CONTROLLER, callbacks_null=True)


@case
def fmi3_null_pointers():
    """The FMI 3.0 controller through ctypes with NULL everywhere the API allows one
    (resource path, log callback, doStep's out-pointers) and where it does not."""
    path = str(Path(CONTROLLER).parent / "fmi3" / Path(CONTROLLER).name)
    md = read_model_description(path)
    unzipped = extract(path)
    atexit.register(shutil.rmtree, unzipped, True)
    so = Path(unzipped) / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
    lib = ctypes.CDLL(str(so))
    P, B, D, S = ctypes.c_void_p, ctypes.c_bool, ctypes.c_double, ctypes.c_size_t
    lib.fmi3InstantiateCoSimulation.restype = P
    lib.fmi3InstantiateCoSimulation.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p,
                                                B, B, B, B, P, S, P, P, P]
    for fn in ("fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3DoStep",
               "fmi3GetFloat64", "fmi3SetFMUState", "fmi3GetFMUState", "fmi3FreeFMUState",
               "fmi3Terminate"):
        getattr(lib, fn).restype = ctypes.c_int
    lib.fmi3EnterInitializationMode.argtypes = [P, B, D, D, B, D]
    lib.fmi3ExitInitializationMode.argtypes = [P]
    lib.fmi3Terminate.argtypes = [P]
    lib.fmi3DoStep.argtypes = [P, D, D, B, P, P, P, P]
    lib.fmi3GetFloat64.argtypes = [P, P, S, P, S]
    lib.fmi3SetFMUState.argtypes = [P, P]
    lib.fmi3GetFMUState.argtypes = [P, P]
    lib.fmi3FreeFMUState.argtypes = [P, P]
    lib.fmi3FreeInstance.argtypes = [P]
    lib.fmi3FreeInstance.restype = None
    tok = md.guid.encode()
    st = {}
    st["instantiate_null_name"] = bool(lib.fmi3InstantiateCoSimulation(
        None, tok, None, False, False, False, False, None, 0, None, None, None))
    st["instantiate_bad_token"] = bool(lib.fmi3InstantiateCoSimulation(
        b"raw", b"{nope}", None, False, False, False, False, None, 0, None, None, None))
    c = lib.fmi3InstantiateCoSimulation(b"raw", tok, None, False, False, False, False,
                                        None, 0, None, None, None)
    st["instantiated"] = bool(c)
    st["step_null_instance"] = lib.fmi3DoStep(None, 0.0, 1e-3, False, None, None, None, None)
    st["enter"] = lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
    st["exit"] = lib.fmi3ExitInitializationMode(c)
    st["step_null_outs"] = lib.fmi3DoStep(c, 0.0, 1e-3, False, None, None, None, None)
    out = (ctypes.c_double * 2)()
    vr = (ctypes.c_uint32 * 2)(0, 1)
    st["get"] = lib.fmi3GetFloat64(c, vr, 2, out, 2)
    st["time"] = out[0]
    st["get_state_null"] = lib.fmi3GetFMUState(c, None)
    st["set_state_null"] = lib.fmi3SetFMUState(c, None)
    st["get_null_array"] = lib.fmi3GetFloat64(c, None, 2, out, 2)
    lib.fmi3FreeInstance(None)
    lib.fmi3FreeInstance(c)
    return {"statuses": st}


if __name__ == "__main__":
    print(json.dumps(CASES[sys.argv[1]]()))
