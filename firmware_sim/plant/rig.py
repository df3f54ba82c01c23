"""The tuning rig of the KTH thesis (Fig. 26-27): the airframe held with one degree of freedom.

On the rig the plant holds every state but the free axis's angle (or height) and its rate at the
values it was set to; the controller then tunes one loop with the rest of the vehicle still.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from protocol.errors import ConfigError
from protocol.state_vector import N_STATES, PITCH, ROLL, YAW, P, Q, R, W, Z

#: The states each rig leaves free: an Euler angle and its body rate, or the height and the
#: body's vertical speed (the body is held level, so w is the rate of z).
RIG_FREE_STATES = MappingProxyType({
    "roll": (ROLL, P),
    "pitch": (PITCH, Q),
    "yaw": (YAW, R),
    "z": (Z, W),
})

RIG_AXES = tuple(RIG_FREE_STATES)


def free_mask(axis: str | None) -> np.ndarray:
    """(12,) 1.0 for the states the rig on ``axis`` leaves free (all of them for None).

    Raises
    ------
    ConfigError
        ``axis`` is not one of :data:`RIG_AXES`.
    """
    mask = np.ones(N_STATES)
    if axis is None:
        return mask
    if axis not in RIG_FREE_STATES:
        raise ConfigError(f"unknown rig axis {axis!r} (choose from {', '.join(RIG_AXES)})",
                          key="--rig")
    mask[:] = 0.0
    for i in RIG_FREE_STATES[axis]:
        mask[i] = 1.0
    return mask
