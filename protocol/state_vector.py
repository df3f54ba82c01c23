"""The 12-state vector both sides agree on (KTH thesis eq. 1), SI units, FRD/NED.

``x = [roll, pitch, yaw, p, q, r, u, v, w, x, y, z]``: ZYX Euler angles (rad), body FRD rates
(rad/s), body FRD velocity (m/s), NED position (m).  Estimators, controllers and the plant index
with these names rather than with bare numbers.
"""

from __future__ import annotations

STATE_NAMES: tuple[str, ...] = (
    "roll", "pitch", "yaw", "p", "q", "r", "u", "v", "w", "x", "y", "z",
)
N_STATES = len(STATE_NAMES)

ROLL, PITCH, YAW, P, Q, R, U, V, W, X, Y, Z = range(N_STATES)

ATTITUDE = slice(ROLL, YAW + 1)
RATES = slice(P, R + 1)
VEL_BODY = slice(U, W + 1)
POS_NED = slice(X, Z + 1)

#: The units each state is given in, for tables and JSON.
STATE_UNITS: dict[str, str] = {
    "roll": "rad", "pitch": "rad", "yaw": "rad",
    "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "u": "m/s", "v": "m/s", "w": "m/s",
    "x": "m", "y": "m", "z": "m",
}
