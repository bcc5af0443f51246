"""Type stubs of the extension module uav_erg._native (PyO3)."""

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any, TypedDict

import numpy as np
import numpy.typing as npt

StateLike = Sequence[float] | npt.NDArray[np.float64] | Mapping[str, Sequence[float]]
"""13 numbers p(3), v(3), q(4, scalar first), omega(3), or {p, v, q, omega}."""
Vec3 = Sequence[float] | npt.NDArray[np.float64]

UNIT_QUATERNION_TOL: float
HAS_RERUN: bool
"""Whether the extension module was built with the `rerun` feature (fly(..., rerun=path))."""

class UavErgError(Exception): ...

class ParamError(UavErgError):
    field: str

class ScenarioError(ParamError): ...
class InitialConditionError(ParamError): ...
class DesignError(ParamError): ...
class PlantError(UavErgError): ...
class HarnessIoError(UavErgError): ...

class Scenario:
    @staticmethod
    def from_file(path: str | PathLike[str]) -> Scenario: ...
    @staticmethod
    def from_toml(text: str) -> Scenario: ...
    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Scenario: ...
    @staticmethod
    def paper() -> Scenario: ...
    def with_margins(self, dsm: str, step_rule: str = "field") -> Scenario: ...
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def bounding_radius(self) -> float: ...
    def initial_state(self) -> list[float]: ...
    def reference_at(self, t: float) -> tuple[tuple[float, float, float], float]: ...

class Design:
    def __init__(self, scenario: Scenario, strict: bool = False, plant: str = "ideal") -> None: ...
    @property
    def report(self) -> dict[str, Any]: ...
    def text(self) -> str: ...
    @property
    def all_conditions_hold(self) -> bool: ...
    @property
    def scenario(self) -> Scenario: ...

class StepOutput:
    thrust: float
    torque: tuple[float, float, float]
    w: tuple[float, float, float]
    theta: float
    delta_w: float
    delta_theta: float
    alpha_err: float
    active: int
    active_name: str
    v_out: float
    v_in: float
    phi_in: float
    v_t: float
    v_w: float

class Governor:
    def __init__(
        self, design: Design, state: StateLike, start: tuple[Vec3, float] | None = None
    ) -> None: ...
    @staticmethod
    def at(design: Design, w: Vec3, theta: float) -> Governor: ...
    def step(self, state: StateLike, r: Vec3, phi: float) -> StepOutput: ...
    def output(self, state: StateLike) -> StepOutput: ...
    @property
    def w(self) -> tuple[float, float, float]: ...
    @property
    def theta(self) -> float: ...
    @property
    def design(self) -> Design: ...

class Flight(TypedDict):
    columns: list[str]
    data: npt.NDArray[np.float64]
    trajectory: dict[str, npt.NDArray[np.float64]]
    summary: dict[str, Any]
    design: dict[str, Any]
    rotors: dict[str, npt.NDArray[np.float64]] | None
    rerun: PathLike[str] | None

def fly(
    scenario: Scenario,
    plant: str = "ideal",
    erg: bool = True,
    record: bool = True,
    progress: bool = False,
    rerun: str | PathLike[str] | None = None,
) -> Flight: ...
def plant_names() -> list[str]: ...
def governor_names() -> list[str]: ...
def compare(
    scenario: Scenario,
    governors: str | Sequence[str] | None = None,
    cbf_vertical_weight: float = 1.0,
) -> list[dict[str, Any]]: ...
def default_kappas(dsm: str) -> dict[str, float]: ...
def falsify_shard(
    scenario_text: str,
    budget: int,
    shard: int = 0,
    shards: int = 1,
    seed: int = 1,
    plant: str = "ideal",
    space_text: str | None = None,
) -> bytes: ...
def falsify_merge(
    parts: list[bytes],
    budget: int,
    shards: int,
    seed: int = 1,
    plant: str = "ideal",
    wall_clock_s: float | None = None,
    out: str | PathLike[str] | None = None,
) -> tuple[dict[str, Any], str | None]: ...
def robustness_classes(file_text: str) -> list[str]: ...
def robustness_cases(
    file_text: str,
    class_index: int,
    first_case: int,
    cases: int,
    seed: int = 1,
    plant: str = "quadrotor",
    threads: int = 1,
) -> bytes: ...
def robustness_merge(
    file_text: str,
    parts: list[bytes],
    cases: int,
    seed: int = 1,
    plant: str = "quadrotor",
    wall_clock_s: float = 0.0,
    out: str | PathLike[str] | None = None,
) -> dict[str, Any]: ...
def trajectory_columns() -> list[str]: ...

class Campaign:
    @property
    def aggregate(self) -> dict[str, Any]: ...
    @property
    def cases(self) -> list[dict[str, Any]]: ...
    def jsonl(self) -> bytes: ...
    def write(self, out: str | PathLike[str]) -> None: ...
    @staticmethod
    def merge(
        parts: Sequence[bytes],
        seed: int,
        plant: str = "ideal",
        threads: int = 1,
        wall_clock_s: float = 0.0,
        first_case: int = 0,
    ) -> Campaign: ...
    def __len__(self) -> int: ...

def campaign(
    cases: int,
    seed: int = 1,
    first_case: int = 0,
    plant: str = "ideal",
    threads: int = 0,
    progress: bool = False,
    erg: Mapping[str, float] | None = None,
) -> Campaign: ...
def case_seed(seed: int, case: int) -> int: ...
