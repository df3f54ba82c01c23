"""The headless scenarios of ``quadgs sim``: where the vehicle starts and what it must fly."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, POS_NED, ROLL

from ..control.trajectory import Ellipse, Hold, Step

SCENARIOS = ("hover", "step", "ellipse")

#: Where every scenario hovers (NED, m): 2 m above the origin.
HOME_NED_M = np.array([0.0, 0.0, -2.0])

#: The hover scenario's start: 0.5 m and 10 degrees off the hover point.
HOVER_OFFSET_NED_M = np.array([0.3, -0.3, math.sqrt(0.5**2 - 0.3**2 - 0.3**2)])
HOVER_OFFSET_ROLL_RAD = math.radians(10.0)

STEP_AT_S = 1.0


@dataclass(frozen=True)
class Scenario:
    """A scenario instance.

    Attributes
    ----------
    name : str
    state0 : ndarray (12,)
        Initial true state (the vehicle starts airborne with its rotors at hover speed).
    trajectory : Hold, Step or Ellipse
    duration_s : float
    settle_from_s : float or None
        Settling time is measured from this time (None: not meaningful for this scenario).
    target_ned_m : ndarray (3,)
        Where the vehicle should end up.
    step_axis : int or None
        Index (0..2) of the stepped NED axis, for the overshoot figure.
    """

    name: str
    state0: np.ndarray
    trajectory: object
    duration_s: float
    settle_from_s: float | None
    target_ned_m: np.ndarray
    step_axis: int | None = None
    step_m: float = 0.0


def build_scenario(name: str, params: VehicleParams, *, duration_s: float | None = None,
                   step_axis: str = "x", step_m: float = 2.0,
                   speed_m_s: float = 2.0) -> Scenario:
    """Make scenario ``name`` for ``params``; ``duration_s`` None picks a sensible default."""
    state0 = np.zeros(N_STATES)
    state0[POS_NED] = HOME_NED_M
    if name == "hover":
        state0[POS_NED] = HOME_NED_M + HOVER_OFFSET_NED_M
        state0[ROLL] = HOVER_OFFSET_ROLL_RAD
        return Scenario(name, state0, Hold(HOME_NED_M.copy()), duration_s or 10.0, 0.0,
                        HOME_NED_M.copy())
    if name == "step":
        axes = {"x": 0, "y": 1, "z": 2}
        if step_axis not in axes:
            raise ConfigError(f"step axis must be x, y or z, not {step_axis!r}", key="--axis")
        delta = np.zeros(3)
        # a z step climbs (NED z decreases): stepping down from 2 m would hit the ground
        delta[axes[step_axis]] = -step_m if step_axis == "z" else step_m
        traj = Step(HOME_NED_M.copy(), delta, t_step_s=STEP_AT_S)
        return Scenario(name, state0, traj, duration_s or 10.0, STEP_AT_S, HOME_NED_M + delta,
                        step_axis=axes[step_axis], step_m=float(delta[axes[step_axis]]))
    if name == "ellipse":
        traj = Ellipse(HOME_NED_M.copy(), speed_m_s=speed_m_s)
        return Scenario(name, state0, traj, duration_s or traj.duration_s() + 2.0, None,
                        HOME_NED_M.copy())
    raise ConfigError(f"unknown scenario {name!r} (choose from {', '.join(SCENARIOS)})")
