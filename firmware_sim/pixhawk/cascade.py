"""The onboard cascade PID of the Linköping thesis (§4.3), as a pure class: estimate and
set-point in, body wrench out.

Loops, outer to inner (all run at the controller rate; each limits what it asks of the next):

* **position** (§4.3.4, outer P): position error → velocity set-point, at most ``vel_max``;
* **velocity** (§4.3.4, Figure 4.6, Table 4.2): a PID per body-horizontal axis on the velocity
  error rotated into the heading frame (eqs. 4.4-4.5) → desired pitch and roll, the PID's output
  bounded to ±1 rad as in Figure 4.6 and the tilt to 40° ("no greater than 40°");
* **altitude** (§4.3.1, Figure 4.2): three controllers — a P on altitude limited to a climb rate
  of 2.5 m/s, a PD on climb rate limited to 1.5 m/s², and an accelerometer loop (PI on the
  acceleration error) whose integrator takes up mass and thrust-model errors;
* **attitude** (§4.3.2, Figure 4.3): a P on the angle → body rate, a PID on the rate → angular
  acceleration, times the inertia → torque;
* **heading**: a P on the yaw error whose gain is Table 4.2's "Yaw" column (1 in slow mode,
  0.3 in fast mode: the fast mode gives yaw the lower priority, §4.3.5), then a PI on yaw rate.

Gains: Table 4.2 gives the velocity PIDs and the yaw priority; they are used as printed
(rad of tilt per m/s, per m, per m/s²).  The thesis's Simulink figures for the altitude and
attitude loops are in PX4's normalised units and partly unreadable in the text; the values here
are chosen for this airframe and said why beside each one.  The slow motors (0.178 s lag) set the
inner loops: the rate loop's D is about the motor time constant times its P, which cancels the lag
and leaves a rate loop of about RATE_P rad/s; the attitude P sits a factor of 2.5 below that, and
the velocity loops (≈ 1 rad/s) another factor of 4 below.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from protocol.frames import wrap_pi
from protocol.preset import VehicleParams

from .messages import TrajectorySetpoint, VehicleEstimate
from .pid import Pid


@dataclass(frozen=True)
class VelocityGains:
    """One row of Linköping Table 4.2: the velocity PID (tilt rad per m/s error) and the
    yaw priority (the heading loop's P, 1/s)."""

    p: float
    i: float
    d: float
    yaw: float


#: Table 4.2, "Slow Mode" and "Fast Mode".
SLOW = VelocityGains(p=0.12, i=0.05, d=0.06, yaw=1.0)
FAST = VelocityGains(p=0.2, i=0.01, d=0.12, yaw=0.3)
#: Bound on the velocity integrators' share of the tilt, rad.
VEL_I_LIMIT_RAD = 0.1
#: The speed modes by name (the ``PSC_FAST_MODE`` parameter picks one).
SPEED_MODES: Mapping[str, VelocityGains] = MappingProxyType({"slow": SLOW, "fast": FAST})


@dataclass(frozen=True)
class CascadeGains:
    """Every gain and limit of the cascade (defaults: see the module docstring).

    Attributes
    ----------
    velocity : VelocityGains
        The active row of Table 4.2.
    pos_p : float
        Position P, 1/s (not in the thesis: 0.5/s keeps the position loop a factor of two below
        the velocity loop, ≈ 1 rad/s; a 10 m step overshoots ≈ 6 % in either mode, against
        14-30 % with 0.8-1/s).
    vel_max_m_s : float
        Horizontal speed limit (20 m/s is the airframe's top speed at 45°, §3.2).
    angle_max_rad : float
        Tilt limit, 40° (§4.3.4).
    att_p : float
        Roll/pitch angle P, 1/s.
    rate_p, rate_i, rate_d : float
        Roll/pitch rate PID (rad/s² per rad/s; per rad; per rad/s²).
    rate_max_rad_s : float
        Roll/pitch rate limit.
    yaw_rate_p, yaw_rate_i : float
        Yaw-rate PI.
    yaw_rate_max_rad_s : float
    alt_p : float
        Altitude P, 1/s.
    alt_vel_max_m_s : float
        Climb/descent rate limit, 2.5 m/s (§4.3.1).
    alt_vel_p, alt_vel_d : float
        Climb-rate PD (m/s² per m/s; per m/s²).
    alt_acc_max_m_s2 : float
        Vertical acceleration limit, 1.5 m/s² (§4.3.1).
    acc_p, acc_i : float
        Accelerometer loop PI (per unit; 1/s).
    """

    velocity: VelocityGains = SLOW
    pos_p: float = 0.5
    vel_max_m_s: float = 20.0
    angle_max_rad: float = math.radians(40.0)
    att_p: float = 4.0
    rate_p: float = 10.0
    rate_i: float = 2.0
    rate_d: float = 1.5
    rate_max_rad_s: float = math.radians(200.0)
    yaw_rate_p: float = 4.0
    yaw_rate_i: float = 0.5
    yaw_rate_max_rad_s: float = math.radians(60.0)
    alt_p: float = 1.0
    alt_vel_max_m_s: float = 2.5
    alt_vel_p: float = 3.0
    alt_vel_d: float = 0.3
    alt_acc_max_m_s2: float = 1.5
    acc_p: float = 0.5
    acc_i: float = 2.0


#: The defaults above, as one value.
DEFAULT_GAINS = CascadeGains()


class CascadeController:
    """The cascade (module docstring) for one airframe.

    Parameters
    ----------
    params : VehicleParams
        Mass, inertia and gravity come from the preset.
    gains : CascadeGains
    """

    def __init__(self, params: VehicleParams, gains: CascadeGains = DEFAULT_GAINS):
        self.mass_kg = params.mass_kg
        self.g = params.gravity_m_s2
        self.inertia = tuple(float(i) for i in params.inertia_kg_m2)
        # velocity PIDs: output ±1 rad as Figure 4.6; the integrator trims drag and wind
        # (0.1 rad of tilt) and no more, else it winds up during position moves
        self._vel_fwd = Pid(0, out_limit=1.0, i_limit=VEL_I_LIMIT_RAD, d_cutoff_hz=5.0)
        self._vel_right = Pid(0, out_limit=1.0, i_limit=VEL_I_LIMIT_RAD, d_cutoff_hz=5.0)
        self._climb = Pid(0, d_cutoff_hz=5.0)
        self._acc = Pid(0, i_limit=4.0)
        self._rate = [Pid(0, i_limit=5.0, d_cutoff_hz=30.0) for _ in range(2)]
        self._yaw_rate = Pid(0, i_limit=1.0)
        self.set_gains(gains)
        self.reset()

    def set_gains(self, gains: CascadeGains) -> None:
        """Use new gains from the next step on (integrators kept)."""
        self.gains = g = gains
        for pid in (self._vel_fwd, self._vel_right):
            pid.set_gains(g.velocity.p, g.velocity.i, g.velocity.d)
        self._climb.set_gains(g.alt_vel_p, 0.0, g.alt_vel_d)
        self._climb.out_limit = g.alt_acc_max_m_s2
        self._acc.set_gains(g.acc_p, g.acc_i, 0.0)
        for pid in self._rate:
            pid.set_gains(g.rate_p, g.rate_i, g.rate_d)
        self._yaw_rate.set_gains(g.yaw_rate_p, g.yaw_rate_i, 0.0)

    def reset(self) -> None:
        """Forget every integrator and the held heading (disarmed)."""
        self._reset_loops()
        self.hold_yaw_rad: float | None = None
        self.attitude_sp_rad = (0.0, 0.0, 0.0)

    def _reset_loops(self) -> None:
        for pid in (self._vel_fwd, self._vel_right, self._climb, self._acc, *self._rate,
                    self._yaw_rate):
            pid.reset()

    # -- the loops ------------------------------------------------------------------------
    def update(self, est: VehicleEstimate, sp: TrajectorySetpoint,
               dt_s: float) -> tuple[float, float, float, float]:
        """One step: the body wrench ``(thrust_n, tau_x, tau_y, tau_z)`` (N, N·m, FRD).

        On the ground the integrators are held at zero: they would wind up against the
        ground's reaction before take-off and after touchdown.
        """
        if est.landed:
            self._reset_loops()
        roll, pitch, yaw = est.euler_rad
        vel_sp = self._velocity_setpoint(est, sp)
        roll_sp, pitch_sp = self._tilt(est, vel_sp, yaw, dt_s)
        acc_down = self._vertical(est, sp, dt_s)
        yaw_rate_sp = self._heading(sp, yaw)
        self.attitude_sp_rad = (roll_sp, pitch_sp, self.hold_yaw_rad
                                if self.hold_yaw_rad is not None else yaw)
        g = self.gains
        p, q, r = est.rates_frd_rad_s
        lim = g.rate_max_rad_s
        p_sp = min(max(g.att_p * (roll_sp - roll), -lim), lim)
        q_sp = min(max(g.att_p * (pitch_sp - pitch), -lim), lim)
        ixx, iyy, izz = self.inertia
        tau_x = ixx * self._rate[0].update(p_sp - p, dt_s)
        tau_y = iyy * self._rate[1].update(q_sp - q, dt_s)
        tau_z = izz * self._yaw_rate.update(yaw_rate_sp - r, dt_s)
        tilt = max(math.cos(roll) * math.cos(pitch), 0.5)
        thrust = self.mass_kg * max(self.g - acc_down, 0.0) / tilt
        return thrust, tau_x, tau_y, tau_z

    def _velocity_setpoint(self, est: VehicleEstimate, sp: TrajectorySetpoint):
        g = self.gains
        out = []
        for axis in (0, 1):
            pos, vel = sp.pos_ned_m[axis], sp.vel_ned_m_s[axis]
            ff = 0.0 if math.isnan(vel) else vel
            if not math.isnan(pos):
                out.append(g.pos_p * (pos - est.pos_ned_m[axis]) + ff)
            else:
                out.append(ff)
        speed = math.hypot(out[0], out[1])
        if speed > g.vel_max_m_s:
            k = g.vel_max_m_s / speed
            out = [v * k for v in out]
        return out

    def _tilt(self, est: VehicleEstimate, vel_sp, yaw: float, dt_s: float):
        e_n = vel_sp[0] - est.vel_ned_m_s[0]
        e_e = vel_sp[1] - est.vel_ned_m_s[1]
        cy, sy = math.cos(yaw), math.sin(yaw)
        e_fwd = cy * e_n + sy * e_e              # Linköping eq. 4.4
        e_right = -sy * e_n + cy * e_e           # eq. 4.5
        # the D terms act on the measured acceleration, not on the error: a velocity step
        # does not kick the tilt to its limit
        a_n, a_e = est.accel_ned_m_s2[0], est.accel_ned_m_s2[1]
        pitch_sp = -self._vel_fwd.update(e_fwd, dt_s, -(cy * a_n + sy * a_e))  # nose down: fwd
        roll_sp = self._vel_right.update(e_right, dt_s, -(-sy * a_n + cy * a_e))
        tilt = math.hypot(roll_sp, pitch_sp)
        limit = self.gains.angle_max_rad
        if tilt > limit:
            roll_sp, pitch_sp = roll_sp * limit / tilt, pitch_sp * limit / tilt
        return roll_sp, pitch_sp

    def _vertical(self, est: VehicleEstimate, sp: TrajectorySetpoint, dt_s: float) -> float:
        """The commanded acceleration, NED down, m/s²."""
        g = self.gains
        z_sp, vz_ff = sp.pos_ned_m[2], sp.vel_ned_m_s[2]
        vz_sp = 0.0 if math.isnan(vz_ff) else vz_ff
        if not math.isnan(z_sp):
            vz_sp += g.alt_p * (z_sp - est.pos_ned_m[2])
        vz_sp = min(max(vz_sp, -g.alt_vel_max_m_s), g.alt_vel_max_m_s)
        acc_sp = self._climb.update(vz_sp - est.vel_ned_m_s[2], dt_s)
        return acc_sp + self._acc.update(acc_sp - est.accel_ned_m_s2[2], dt_s)

    def _heading(self, sp: TrajectorySetpoint, yaw: float) -> float:
        g = self.gains
        if not math.isnan(sp.yaw_rad):
            self.hold_yaw_rad = sp.yaw_rad
        elif not math.isnan(sp.yaw_rate_rad_s):
            self.hold_yaw_rad = None
            return min(max(sp.yaw_rate_rad_s, -g.yaw_rate_max_rad_s), g.yaw_rate_max_rad_s)
        elif self.hold_yaw_rad is None:
            self.hold_yaw_rad = yaw
        rate = g.velocity.yaw * wrap_pi(self.hold_yaw_rad - yaw)
        return min(max(rate, -g.yaw_rate_max_rad_s), g.yaw_rate_max_rad_s)
