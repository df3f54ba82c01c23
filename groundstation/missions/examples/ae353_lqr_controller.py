"""An example controller for ``quadgs mission race --controller-module FILE.py``.

The AE353 race template's interface (``make_controller() -> (controller, name)``, ``reset()``,
``run(**kwargs) -> [tau_x, tau_y, tau_z, f_z]``), self-contained with numpy only, as the
course's rules ask.  Everything is in the course's z-up frame (x forward, y left, z up; roll
about x, pitch about y, yaw about z, right-handed).

The pose comes straight from the four markers: the position is their mean less the markers'
common height offset, roll and pitch from the height differences across the arms, yaw from the
direction of the front arm; velocities and rates from their change, low-passed.  A cascade
flies it: a position PD (with an aim point that moves towards, and through, the next gate at a
bounded speed, after climbing to half the gate's height) asks for an acceleration, which sets
the thrust and the tilt; an attitude PD sets the torques.  It flies the course, not fast (the
ground station's own race pilot plans a minimum-snap path).

``position_estimate`` is the pose's position, for the ground station's RMSE figure.
"""

import numpy as np

MASS_KG = 0.5
INERTIA = np.array([2.3e-3, 2.3e-3, 4.0e-3])
G = 9.81
ARM_M, MARKER_UP_M = 0.25, 0.046875
FZ_MAX, TAU_MAX = 14.72, 0.03
SPEED_M_S = 2.5        # how fast the aim point moves towards the gate
AHEAD_M = 1.5          # how far past the gate the aim point goes (through it)
MAX_TILT_RAD = 0.5
KP_POS, KD_POS = 2.0, 2.5          # 1/s^2, 1/s
KP_ATT, KD_ATT = 120.0, 18.0       # 1/s^2, 1/s (times the inertia: torque)
SMOOTH = 0.3                       # low-pass of the differentiated pose, per step


def _pose(m1, m2, m3, m4):
    """Position (3) and roll, pitch, yaw from the markers: front, left, back, right."""
    pos = (m1 + m2 + m3 + m4) / 4.0
    pos[2] -= MARKER_UP_M
    front, left = (m1 - m3) / (2 * ARM_M), (m2 - m4) / (2 * ARM_M)
    yaw = np.arctan2(front[1], front[0])
    pitch = -np.arcsin(np.clip(front[2], -1.0, 1.0))       # nose up is negative about y
    roll = np.arcsin(np.clip(left[2], -1.0, 1.0))           # left side up is positive
    return pos, np.array([roll, pitch, yaw])


class MarkerPdRacer:
    def reset(self):
        self.aim = None
        self.last = None
        self.vel = np.zeros(3)
        self.rates = np.zeros(3)
        self.position_estimate = np.zeros(3)

    def __init__(self):
        self.reset()

    def run(self, **kwargs):
        dt = kwargs["dt"]
        pos, att = _pose(*(np.asarray(kwargs[f"mocap_{i}"], float) for i in range(1, 5)))
        if self.last is not None:
            d_att = att - self.last[1]
            d_att[2] = (d_att[2] + np.pi) % (2 * np.pi) - np.pi
            self.vel += SMOOTH * ((pos - self.last[0]) / dt - self.vel)
            self.rates += SMOOTH * (d_att / dt - self.rates)
        self.last = (pos, att)
        self.position_estimate = pos
        gate = np.asarray(kwargs["next_gate"], float) + AHEAD_M * np.asarray(kwargs["dir_gate"])
        if self.aim is None:
            self.aim = pos.copy()
        step = gate - self.aim
        if pos[2] < 0.5 * gate[2]:            # take off before heading for the gate
            step[0:2] = 0.0
        dist = float(np.linalg.norm(step))
        if dist > SPEED_M_S * dt:
            step *= SPEED_M_S * dt / dist
        self.aim = self.aim + step
        acc = KP_POS * (self.aim - pos) + KD_POS * (step / dt - self.vel)
        acc[2] += G
        # tilt the thrust along acc, in the heading frame: +x wants the nose down (pitch
        # positive about y-left), +y the left side down (roll negative); both bounded
        c, s = np.cos(att[2]), np.sin(att[2])
        ax, ay = c * acc[0] + s * acc[1], -s * acc[0] + c * acc[1]
        pitch_des = np.clip(np.arctan2(ax, acc[2]), -MAX_TILT_RAD, MAX_TILT_RAD)
        roll_des = np.clip(np.arctan2(-ay, acc[2]), -MAX_TILT_RAD, MAX_TILT_RAD)
        err = np.array([roll_des, pitch_des, 0.0]) - att
        err[2] = (err[2] + np.pi) % (2 * np.pi) - np.pi
        tau = INERTIA * (KP_ATT * err - KD_ATT * self.rates)
        tau = np.clip(tau, -TAU_MAX, TAU_MAX)
        f_z = float(np.clip(MASS_KG * acc[2] / (np.cos(att[0]) * np.cos(att[1])), 0, FZ_MAX))
        return [float(tau[0]), float(tau[1]), float(tau[2]), f_z]


def make_controller():
    return MarkerPdRacer(), "quadstack example (marker pose, PD cascade)"
