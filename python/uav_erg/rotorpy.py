"""The ERG as a RotorPy controller.

:class:`ERGController` implements RotorPy's controller interface
(``update(t, state, flat_output)`` -> control dict) for ``control_abstraction='cmd_ctbm'``
(collective thrust and body moments): each call converts RotorPy's state to uav-erg's
frames (:mod:`uav_erg.frames`), runs one :meth:`uav_erg.Governor.step` (the cascade
controller and the Explicit Reference Governor of the Rust core), and returns the
command in RotorPy's frames. The governor integrates (w, theta) with the scenario's
``erg.erg_step``: run RotorPy's ``Environment`` with ``sim_rate = 1 / erg_step``
(checked on every call).

The guidance reference (r, phi) is the scenario's schedule (``reference="scenario"``,
the default) or RotorPy's trajectory (``reference="trajectory"``: ``flat_output['x']``
and ``flat_output['yaw']``, converted), so a RotorPy trajectory drives the governor.

:func:`rotorpy_params` builds RotorPy's ``quad_params`` for a scenario from its
``[vehicle]`` and ``[rotors]`` sections (the same vehicle as ``--plant quadrotor``).

RotorPy must be installed (``pip install rotorpy``); this module imports it lazily.
"""

from __future__ import annotations

import math

import numpy as np

from . import frames
from ._native import Design, Governor, Scenario


def rotorpy_params(scenario: Scenario) -> dict:
    """RotorPy ``quad_params`` for the scenario's vehicle and ``[rotors]`` section.

    Mass and inertia from ``[vehicle]``; rotors on an X frame at ``arm_m`` (RotorPy's
    FLU layout of its Hummingbird: r1 front-left, r2 front-right, r3 back-right,
    r4 back-left, spins +1 -1 +1 -1; RotorPy's allocation inverts its own layout, so
    only the thrust and moment limits matter for ``cmd_ctbm``); ``k_eta = k_f``,
    ``k_m``, rotor speeds, ``tau_m``, rotor drag ``k_d`` (with ``k_z = k_h = k_flap = 0``)
    and frame drag ``c_D`` as the scenario gives them. Without a ``[rotors]`` section
    the rotors are those of ``scenarios/paper.toml`` scaled to the scenario's T_max.
    """
    d = scenario.to_dict()
    veh, lim = d["vehicle"], d["limits"]
    rot = d.get("rotors") or {
        "arm_m": 0.225, "k_f": lim["T_max"] / (4 * 800.0**2), "k_m": 2.5e-7, "w_min": 100.0, "w_max": 800.0,
        "tau_m": 0.001, "k_d": 3.95e-4, "c_d": [0.0126, 0.0126, 0.0252],
    }
    j = veh["J"]
    a = rot["arm_m"] / math.sqrt(2.0)
    c_d = rot.get("c_d", [0.0, 0.0, 0.0])
    return {
        "mass": veh["m"],
        "Ixx": j[0][0], "Iyy": j[1][1], "Izz": j[2][2],
        # RotorPy's body is FLU: the products of inertia of an FRD J change sign in xy, xz
        "Ixy": -j[0][1], "Ixz": -j[0][2], "Iyz": j[1][2],
        "num_rotors": 4,
        "rotor_radius": 0.127,
        "rotor_pos": {
            "r1": np.array([a, a, 0.0]),
            "r2": np.array([a, -a, 0.0]),
            "r3": np.array([-a, -a, 0.0]),
            "r4": np.array([-a, a, 0.0]),
        },
        "rotor_directions": np.array([1, -1, 1, -1]),
        "rI": np.array([0.0, 0.0, 0.0]),
        "c_Dx": c_d[0], "c_Dy": c_d[1], "c_Dz": c_d[2],
        "k_eta": rot["k_f"],
        "k_m": rot["k_m"],
        "k_d": rot.get("k_d", 0.0),
        "k_z": 0.0,
        "k_h": 0.0,
        "k_flap": 0.0,
        "tau_m": rot["tau_m"],
        "rotor_speed_min": rot["w_min"],
        "rotor_speed_max": rot["w_max"],
        "motor_noise_std": 0.0,
    }


def hover_rotor_speed(params: dict) -> float:
    """The rotor speed that holds the vehicle's weight [rad/s] (RotorPy's g = 9.81)."""
    return math.sqrt(params["mass"] * 9.81 / (4 * params["k_eta"]))


def initial_state(scenario: Scenario, params: dict) -> dict:
    """RotorPy's initial state for the scenario's initial state, rotors at hover speed."""
    s = frames.state_to_rotorpy(scenario.initial_state())
    s["wind"] = np.zeros(3)
    s["rotor_speeds"] = np.full(4, hover_rotor_speed(params))
    return s


class ERGController:
    """RotorPy controller (``cmd_ctbm``) running uav-erg's cascade + ERG.

    ``update`` returns RotorPy's control keys (``cmd_thrust`` [N] and ``cmd_moment``
    [N m, FLU body] are the commands; ``cmd_q`` is the attitude the cascade steers to
    is not exposed by the core, so it is the current one; the other RotorPy keys are
    zeros) plus the governor's ``erg_w`` (RotorPy world), ``erg_theta`` (RotorPy yaw),
    ``erg_delta_w`` and ``erg_active`` (the margin code of the trajectory CSV), which
    RotorPy stacks into its ``control`` arrays.
    """

    def __init__(self, scenario: Scenario, reference: str = "scenario", plant: str = "ideal"):
        if reference not in ("scenario", "trajectory"):
            raise ValueError(f"reference must be 'scenario' or 'trajectory', not {reference!r}")
        self.scenario = scenario
        # the design's plant (uav_erg.Design): "quadrotor" declares the scenario's (or the
        # paper's) rotors, which rotorpy_params gives RotorPy's Multirotor, so that the
        # certificate covers their lag, drag and capacity; "ideal" (the default, as
        # uav_erg.fly's) certifies the rigid body
        self.design = Design(scenario, plant=plant)
        self.reference = reference
        self.step_s = scenario.to_dict()["erg"]["erg_step"]
        self.governor: Governor | None = None
        self._last_t: float | None = None

    def reset(self) -> None:
        """Forget the governor: the next ``update`` starts it at the state it gets."""
        self.governor = None
        self._last_t = None

    def update(self, t: float, state: dict, flat_output: dict) -> dict:
        if self._last_t is not None and abs(t - self._last_t - self.step_s) > 1e-9:
            raise ValueError(
                f"ERGController: update at t = {t} after t = {self._last_t}: the governor's step is "
                f"erg.erg_step = {self.step_s} s; run RotorPy with sim_rate = {1.0 / self.step_s:g}"
            )
        self._last_t = t
        x = frames.state_from_rotorpy(state)
        if self.governor is None:
            self.governor = Governor(self.design, x)  # eq. 56 at the start
        if self.reference == "scenario":
            r, phi = self.scenario.reference_at(t)
        else:
            r, phi = frames.vec(flat_output["x"]), frames.yaw_from_rotorpy(flat_output["yaw"])
        o = self.governor.step(x, r, phi)
        return {
            "cmd_thrust": o.thrust,
            "cmd_moment": frames.vec(o.torque),
            "cmd_q": np.asarray(state["q"], dtype=np.float64),
            "cmd_w": np.zeros(3),
            "cmd_v": np.zeros(3),
            "cmd_acc": np.zeros(3),
            "cmd_motor_speeds": np.zeros(4),
            "cmd_motor_thrusts": np.zeros(4),
            "erg_w": frames.vec(o.w),
            "erg_theta": frames.yaw_from_rotorpy(o.theta),
            "erg_delta_w": o.delta_w,
            "erg_active": o.active,
        }


class ScheduleTrajectory:
    """A RotorPy trajectory (``update(t)`` -> flat outputs) holding the scenario's
    piecewise-constant reference, converted to RotorPy's frame (for RotorPy's plots and
    for ``ERGController(reference="trajectory")``)."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario

    def update(self, t: float) -> dict:
        r, phi = self.scenario.reference_at(t)
        z = np.zeros(3)
        return {"x": frames.vec(r), "x_dot": z, "x_ddot": z, "x_dddot": z, "x_ddddot": z,
                "yaw": frames.yaw_from_rotorpy(phi), "yaw_dot": 0.0, "yaw_ddot": 0.0}


def fly(scenario: Scenario, t_final: float | None = None, wind=None, aero: bool = True,
        reference: str = "scenario", params: dict | None = None) -> dict:
    """Fly the scenario in RotorPy's ``Environment`` (``Multirotor`` with ``cmd_ctbm``,
    :func:`rotorpy_params`, rotors starting at hover speed, the given RotorPy wind
    object or none, ``sim_rate = 1 / erg_step``). Returns RotorPy's result dict
    (``time``, ``state``, ``control``, ``flat``, ...) in RotorPy's frames."""
    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from rotorpy.world import World

    params = params or rotorpy_params(scenario)
    vehicle = Multirotor(params, initial_state=initial_state(scenario, params),
                         control_abstraction="cmd_ctbm", aero=aero)
    controller = ERGController(scenario, reference=reference)
    d = scenario.to_dict()
    # RotorPy's default world is a 6 m box; give it room (it has no obstacles: the
    # scenario's walls and spheres are the ERG's constraints, checked by the caller)
    far = 1e3
    world = World.empty((-far, far, -far, far, -far, far))
    env = Environment(vehicle=vehicle, controller=controller, trajectory=ScheduleTrajectory(scenario),
                      wind_profile=wind or NoWind(), world=world, sim_rate=round(1.0 / d["erg"]["erg_step"]))
    return env.run(t_final=t_final or d["duration_s"], terminate=False, plot=False, verbose=False)
