"""The paper flight in DNV's libcosim (Open Simulation Platform, `libcosimpy`): the
FMI 2.0 controller and plant FMUs as two slaves of a fixed-step execution,
connected plant state -> controller inputs, controller command -> plant inputs.

libcosim's fixed-step algorithm steps all slaves from t to t + h at once and then
transfers the outputs (a Jacobi scheme); the fmpy loop of fmu/examples/closed_loop.py
steps the controller first and hands its command to the plant within the same step
(Gauss-Seidel). So in libcosim the plant applies the command of the previous sample:
one extra macro step (1 ms) of delay, hence a small, bounded difference between the
two flights (the tests state the tolerance)."""

from __future__ import annotations

import numpy as np
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

import closed_loop as cl

NS = 1_000_000_000
log_output_level(CosimLogLevel.WARNING)  # not every FMI call (the FMUs' own errors still show)


def refs(execution, index) -> dict:
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def record(execution, observer, ci, pi, n, cvr, pvr):
    """`n` rows (cl.COLUMNS) of the running execution, one per macro step."""
    cout = [cvr[a] for a in cl.OUTPUTS]
    pstate = [pvr[a] for a in cl.STATE]
    active = [cvr["active_constraint"]]
    reference = list(cl.PAPER_REFERENCE)
    rows = []
    for k in range(n):
        x = observer.last_real_values(pi, pstate)
        out = observer.last_real_values(ci, cout)
        act = observer.last_integer_values(ci, active)[0]
        rows.append([0.0, *x, *reference, *out, act])
        execution.step()
    rows = np.array(rows, dtype=float)
    return rows


def wire(execution, ci, pi):
    cvr, pvr = refs(execution, ci), refs(execution, pi)
    for a in cl.STATE:
        assert execution.connect_real_variables(pi, pvr[a], ci, cvr[a]) == 0, a
    for a in cl.COMMAND:
        assert execution.connect_real_variables(ci, cvr[a], pi, pvr[a]) == 0, a
    return cvr, pvr


def fly_libcosim_ssp(ssp_file, duration=60.0, step=1e-3) -> np.ndarray:
    """The closed loop as libcosim loads it from the SSP file (its connections and
    parameter sets), recorded as `fly_libcosim` does."""
    execution = CosimExecution.from_ssp_file(str(ssp_file), step_size=int(round(step * NS)))
    ci = execution.slave_index_from_instance_name("controller")
    pi = execution.slave_index_from_instance_name("plant")
    cvr, pvr = refs(execution, ci), refs(execution, pi)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    n = round(duration / step) + 1
    rows = record(execution, observer, ci, pi, n, cvr, pvr)
    rows[:, 0] = np.arange(n) * step
    return rows


def fly_libcosim_osp(osp_file, duration=60.0, step=1e-3) -> np.ndarray:
    """The closed loop from OspSystemStructure.xml (libcosim's own format)."""
    execution = CosimExecution.from_osp_config_file(str(osp_file))
    ci = execution.slave_index_from_instance_name("controller")
    pi = execution.slave_index_from_instance_name("plant")
    cvr, pvr = refs(execution, ci), refs(execution, pi)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    n = round(duration / step) + 1
    rows = record(execution, observer, ci, pi, n, cvr, pvr)
    rows[:, 0] = np.arange(n) * step
    return rows


def read_ssp_fmpy(ssp_file):
    """The SSP as fmpy reads it (`fmpy.ssp.ssd.read_ssd`, schema-validated): the
    extracted FMU paths, the connections (start element, connector, end element,
    connector) and each component's parameter set {name: value}."""
    from fmpy import extract
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssp_file))
    root = extract(str(ssp_file))
    fmus, params = {}, {}
    for c in ssd.system.elements:
        fmus[c.name] = f"{root}/{c.source}"
        values = {}
        for b in c.parameterBindings:
            for ps in b.parameterValues:
                for p in ps.parameters:
                    values[p.name] = int(p.value) if p.type == "Integer" else float(p.value)
        params[c.name] = values
    conns = sorted((x.startElement, x.startConnector, x.endElement, x.endConnector)
                   for x in ssd.system.connections)
    return fmus, conns, params, root


def fly_libcosim(controller_fmu, plant_fmu, duration=60.0, step=1e-3) -> np.ndarray:
    execution = CosimExecution.from_step_size(step_size=int(round(step * NS)))
    ci = execution.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu), instance_name="controller"))
    pi = execution.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant"))
    cvr, pvr = wire(execution, ci, pi)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    n = round(duration / step) + 1
    rows = record(execution, observer, ci, pi, n, cvr, pvr)
    rows[:, 0] = np.arange(n) * step
    return rows
