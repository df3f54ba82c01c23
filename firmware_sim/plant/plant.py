"""The simulated airframe: a scheduler *world* integrated in fixed RK4 steps (1 kHz default)."""

from __future__ import annotations

import numpy as np

from protocol.errors import ConfigError
from protocol.frames import rot_body_to_ned
from protocol.mixer import actuation_for, allocation_matrix
from protocol.preset import VehicleParams

from . import layout as lay
from .kernels import KERNELS as kn
from .power import PowerReading, PowerState
from .rig import free_mask
from .spikes import MotorSpikes
from .truth import RigidBodyTruth


class Plant:
    """Nonlinear 6-DoF quadrotor with motor lag, drag, gyroscopics, payload and disturbances.

    Parameters
    ----------
    params : VehicleParams
        The airframe (a shipped preset or a perturbed copy for Monte Carlo).
    state12 : array_like (12,), optional
        Initial state in the order of :mod:`protocol.state_vector`; at rest at the origin by
        default.
    on_ground : bool, optional
        Start resting on the ground plane (z = 0).  Default: true when the initial z is 0.
    hovering : bool
        Start the rotors at the hover speed (so a vehicle started in the air does not sag while
        its motors spin up).
    t0_us : int
        Simulated time of ``state12``.
    step_us : int, optional
        Integration step; the preset's ``rates.plant_hz`` by default.
    rig : str, optional
        Mount the airframe on the tuning rig with this axis free (:mod:`.rig`): every other
        state stays at its initial value.
    spikes : MotorSpikes, optional
        Motor-current spikes (needs a power-train setup).

    Notes
    -----
    The plant advances only on its step grid: ``advance_to(t)`` integrates every whole step up to
    ``t``; a command set at ``t`` acts from the next step boundary, as in lockstep SITL.

    With a power-train setup (``params.power``) the rotors are driven by BLDC motors on a LiPo
    pack (:mod:`.power_kernels`): the command is the ESC duty times the full-duty speed
    ``motors.omega_max_rad_s``, as the ground station's pulse means it.  Without a setup, a rig
    or spikes the plant runs the plain kernel of :mod:`.dynamics`, untouched.
    """

    def __init__(self, params: VehicleParams, *, state12=None, on_ground: bool | None = None,
                 hovering: bool = False, t0_us: int = 0, step_us: int | None = None,
                 rig: str | None = None, spikes: MotorSpikes | None = None):
        self.params = params
        self.actuation = actuation_for(params)
        self.step_us = int(step_us or params.rates.plant_step_us)
        self._dt_s = self.step_us / 1e6
        self.t_us = int(t0_us)
        self.x = np.zeros(lay.N_PLANT_STATES)
        if state12 is not None:
            self.x[:12] = np.asarray(state12, dtype=float)
        self.cmd = np.zeros(4)
        self.prm = np.zeros(lay.N_PRM)
        self._fill_params(params)
        if params.actuation == "rotors":
            self.alloc = allocation_matrix(params)
            self.spin = params.rotors.spin_signs().astype(float)
        else:
            self.alloc = np.eye(4)
            self.spin = np.zeros(4)
        self.ext = np.zeros(9)
        self.contact = np.zeros(3)
        if on_ground is None:
            on_ground = self.x[11] >= 0.0
        self.contact[0] = 1.0 if on_ground else 0.0
        if hovering:
            self.cmd[:] = self.hover_command()
            self.x[12:] = self.cmd
            if params.power is not None:      # the command is a duty: spin at what it holds
                self.x[12:] = self.actuation.steady_speed_rad_s(self.cmd)
        self._payloads: list[tuple[int, float]] = []
        self.rig = rig
        self.power: PowerState | None = None
        self._init_power_train(params, rig, spikes)

    def _init_power_train(self, params: VehicleParams, rig: str | None,
                          spikes: MotorSpikes | None) -> None:
        self.spikes = spikes
        self._spike_a = np.zeros(4)
        self._free = free_mask(rig)
        # a rig that holds the position holds the weight too: the accelerometer feels only g
        self._held_in_place = rig is not None and self._free[9:12].sum() == 0
        self._extended = params.power is not None or rig is not None
        if spikes is not None and params.power is None:
            raise ConfigError("motor-current spikes need a power-train setup", key="--spikes")
        if params.power is not None:
            self.power = PowerState(params.power, params.rotors.torque_coeff,
                                    params.motors.omega_max_rad_s * params.motors.gain)
            self.prm[lay.P_TAU] = 0.0     # the motors' own dynamics replace the lag
            self._pwr, self._soc_pts = self.power.pwr, self.power.soc_pts
            self._ocv_v, self._pst = self.power.ocv_v, self.power.pst
        else:
            self._pwr, self._soc_pts, self._ocv_v, self._pst = PowerState.unpowered()

    def _fill_params(self, p: VehicleParams) -> None:
        prm = self.prm
        prm[lay.P_MASS] = p.mass_kg
        prm[lay.P_IXX], prm[lay.P_IYY], prm[lay.P_IZZ] = p.inertia_kg_m2
        prm[lay.P_G] = p.gravity_m_s2
        prm[lay.P_KD_X], prm[lay.P_KD_Y], prm[lay.P_KD_Z] = p.drag_linear_n_s_m
        prm[lay.P_KD_QUAD] = p.drag_quadratic_n_s2_m2
        if p.actuation == "rotors":
            prm[lay.P_TAU] = p.motors.time_constant_s
            prm[lay.P_JR] = p.rotors.rotor_inertia_kg_m2
            prm[lay.P_WRENCH_MODE] = 0.0
        else:
            prm[lay.P_TAU] = p.wrench.time_constant_s
            prm[lay.P_WRENCH_MODE] = 1.0

    # -- inputs ---------------------------------------------------------------------------
    def hover_command(self) -> np.ndarray:
        """Actuator command that holds the current mass in level hover."""
        weight = self.prm[lay.P_MASS] * self.prm[lay.P_G]
        return self.actuation.command_from_wrench(np.array([weight, 0.0, 0.0, 0.0]))

    def set_command(self, command) -> None:
        """Set the actuator command: rotor speeds (rad/s) or, for a wrench preset, the wrench."""
        self.cmd[:] = command

    def apply_pwm(self, pwm_us) -> None:
        """What the ESCs do with four pulses (µs)."""
        self.cmd[:] = self.actuation.command_list_from_pwm(pwm_us)

    def motors_off(self) -> None:
        self.cmd[:] = self.actuation.command_from_pwm(self.actuation.motors_off_pwm())

    def set_disturbance(self, force_ned_n=(0.0, 0.0, 0.0), moment_frd_nm=(0.0, 0.0, 0.0)) -> None:
        """A constant external force (NED, N) and moment (body FRD, N*m) from now on."""
        self.ext[lay.E_FORCE:lay.E_FORCE + 3] = force_ned_n
        self.ext[lay.E_MOMENT:lay.E_MOMENT + 3] = moment_frd_nm

    def set_wind(self, wind_ned_m_s=(0.0, 0.0, 0.0)) -> None:
        self.ext[lay.E_WIND:lay.E_WIND + 3] = wind_ned_m_s

    def schedule_payload(self, t_us: int, delta_mass_kg: float) -> None:
        """Change the mass by ``delta_mass_kg`` at ``t_us`` (picked up or dropped payload)."""
        self._payloads.append((int(t_us), float(delta_mass_kg)))
        self._payloads.sort()

    # -- time -----------------------------------------------------------------------------
    def advance_to(self, t_us: int) -> None:
        """Integrate every whole step up to ``t_us`` (the scheduler's world hook)."""
        spikes = self.spikes
        while spikes is not None and spikes.next_change_us <= t_us:
            self._advance_payloads(spikes.next_change_us)
            spikes.change(self._spike_a)
        self._advance_payloads(t_us)

    def _advance_payloads(self, t_us: int) -> None:
        while self._payloads and self._payloads[0][0] <= t_us:
            t_change, dm = self._payloads.pop(0)
            self._integrate_to(t_change)
            self.prm[lay.P_MASS] = max(1e-6, self.prm[lay.P_MASS] + dm)
        self._integrate_to(t_us)

    def _integrate_to(self, t_us: int) -> None:
        n = (int(t_us) - self.t_us) // self.step_us
        if n > 0:
            if self._extended:
                kn.rk4_steps_powered(self.x, self.cmd, self.prm, self.alloc, self.spin, self.ext,
                                     self._pwr, self._soc_pts, self._ocv_v, self._spike_a,
                                     self._free, self._dt_s, n, self.contact, self._pst)
            else:
                kn.rk4_steps(self.x, self.cmd, self.prm, self.alloc, self.spin, self.ext,
                              self._dt_s, n, self.contact)
            self.t_us += n * self.step_us

    # -- outputs --------------------------------------------------------------------------
    @property
    def state12(self) -> np.ndarray:
        return self.x[:12].copy()

    @property
    def on_ground(self) -> bool:
        return bool(self.contact[0] > 0.5)

    @property
    def touchdowns(self) -> int:
        return int(self.contact[2])

    @property
    def last_touchdown_speed_m_s(self) -> float:
        return float(self.contact[1])

    @property
    def battery_v(self) -> float:
        """The pack's terminal voltage now (the preset's fixed voltage without a setup), V."""
        return self.params.battery_v if self.power is None else self.power.bus_v

    def power_reading(self) -> PowerReading | None:
        """The power train's state at the last step (None without a setup)."""
        return None if self.power is None else self.power.reading(self.t_us)

    @property
    def mass_kg(self) -> float:
        return float(self.prm[lay.P_MASS])

    def wrench(self) -> np.ndarray:
        out = np.empty(4)
        kn.wrench_of(self.x, self.alloc, self.prm, out)
        return out

    def derivative(self) -> np.ndarray:
        """dx/dt of the 16 states now (the ground reaction is not included)."""
        out = np.empty(lay.N_PLANT_STATES)
        if self._extended:
            e_v = (0.0 if self.power is None else
                   kn.open_circuit_v(self._soc_pts, self._ocv_v, self.power.soc))
            kn.derivative_powered(self.x, self.cmd, self.prm, self.alloc, self.spin, self.ext,
                                  self._pwr, e_v, self._spike_a, self._free, out,
                                  np.zeros(lay.N_CUR))
        else:
            kn.derivative(self.x, self.cmd, self.prm, self.alloc, self.spin, self.ext, out)
        return out

    def truth(self) -> RigidBodyTruth:
        """The true state at the plant's current step, for sensors and metrics."""
        x = self.x
        rot = rot_body_to_ned(x[0], x[1], x[2])
        g = self.prm[lay.P_G]
        if self.on_ground or self._held_in_place:
            accel = np.zeros(3)
            f_spec = rot.T @ np.array([0.0, 0.0, -g])  # the ground (or the rig) holds it
        else:
            f_spec = np.empty(3)
            kn.specific_force_frd(x, self.prm, self.alloc, self.ext, f_spec)
            accel = rot @ f_spec + np.array([0.0, 0.0, g])
        return RigidBodyTruth(
            t_us=self.t_us, euler_rad=x[0:3].copy(), rates_frd_rad_s=x[3:6].copy(),
            vel_frd_m_s=x[6:9].copy(), pos_ned_m=x[9:12].copy(), vel_ned_m_s=rot @ x[6:9],
            accel_ned_m_s2=accel, specific_force_frd_m_s2=f_spec, rotor_rad_s=x[12:16].copy(),
            on_ground=self.on_ground, mass_kg=self.mass_kg)
