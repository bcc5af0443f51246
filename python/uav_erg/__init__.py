"""uav_erg: constrained multirotor control with an Explicit Reference Governor.

Python bindings of the Rust core (PyO3): the classes and functions below are the
core's and the harness's (``uav-erg`` CLI) own code, with their conventions (SPEC):
z-down world, FRD body, Hamilton quaternion scalar first (body -> world), radians,
SI units.

- :class:`Scenario` (``from_file``, ``from_toml``, ``from_dict``, ``paper``,
  ``with_margins``: the margin kind with that kind's default kappas),
- :class:`Design` (the offline design; ``report`` is ``uav-erg design --json``),
- :class:`Governor` (``step(state, r, phi)`` -> :class:`StepOutput`),
- :func:`fly` (as ``uav-erg fly``; trajectory columns as numpy arrays, summary dict),
- :func:`compare` (as ``uav-erg compare --governors``: :func:`governor_names`),
- :func:`default_kappas` (the margin kind's kappas when none are given),
- :func:`campaign` (as ``uav-erg campaign`` on a case range; -> :class:`Campaign`),
- :func:`robustness_cases`, :func:`robustness_merge` (``uav-erg campaign --robustness``
  in shards),
- :func:`falsify_shard`, :func:`falsify_merge` (``uav-erg falsify --shards K`` in
  shards).

Errors are :class:`UavErgError` subclasses carrying the CLI's messages.
Submodules: :mod:`uav_erg.frames` (RotorPy <-> uav-erg frames),
:mod:`uav_erg.rotorpy` (a RotorPy controller), :mod:`uav_erg.distributed` (campaigns on
Ray), :mod:`uav_erg.tune` (ERG tuning on Ray Tune).
"""

from ._native import (
    HAS_RERUN,
    UNIT_QUATERNION_TOL,
    Campaign,
    Design,
    DesignError,
    Governor,
    HarnessIoError,
    InitialConditionError,
    ParamError,
    PlantError,
    Scenario,
    ScenarioError,
    StepOutput,
    UavErgError,
    campaign,
    case_seed,
    compare,
    default_kappas,
    falsify_merge,
    falsify_shard,
    fly,
    governor_names,
    plant_names,
    robustness_cases,
    robustness_classes,
    robustness_merge,
    trajectory_columns,
)

__all__ = [
    "HAS_RERUN",
    "UNIT_QUATERNION_TOL",
    "Campaign",
    "Design",
    "DesignError",
    "Governor",
    "HarnessIoError",
    "InitialConditionError",
    "ParamError",
    "PlantError",
    "Scenario",
    "ScenarioError",
    "StepOutput",
    "UavErgError",
    "campaign",
    "case_seed",
    "compare",
    "default_kappas",
    "falsify_merge",
    "falsify_shard",
    "fly",
    "governor_names",
    "plant_names",
    "robustness_cases",
    "robustness_classes",
    "robustness_merge",
    "trajectory_columns",
]
