"""The assembled Pixhawk-class vehicle: the Linköping thesis's filming drone.

The single place where this vehicle is put together: the plant (``borgwarner`` preset), the
estimator, the cascade, the commander, the GCS-loss failsafe, the gimbal and the MAVLink
endpoint, wired by thin scheduler tasks that pass typed messages (:mod:`.messages`).  The ground
station's side is :attr:`PixhawkVehicle.host`, a :class:`~.datagram.DatagramEndpoint` that
carries exactly the datagrams UDP would (PROTOCOL.md §5); ``quadsim`` bridges it to a UDP socket.

Tasks (simulated time; lower priority first within a microsecond):

=============  ========  ====================================================================
task           rate      does
=============  ========  ====================================================================
control        250 Hz    estimate ← truth + noise; commander → set-point; cascade → motors
commander      50 Hz     GCS-loss failsafe check, STATUSTEXT out
gimbal         50 Hz     gimbal manager (ROI) and device motion
MAVLink        on input  commands, parameters, set-points; streams at their SR_* rates
=============  ========  ====================================================================
"""

from __future__ import annotations

import numpy as np

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler, s_to_us
from protocol.mavlink import SigningKey
from protocol.preset import VehicleParams

from .cascade import CascadeController
from .commander import Commander, Spin
from .datagram import DatagramPipe
from .endpoint import MavlinkEndpoint
from .estimator import DEFAULT_NOISE, EstimateNoise, NoisyTruthEstimator
from .failsafe import GcsLossFailsafe
from .gimbal import GimbalDevice, GimbalLimits, GimbalManager
from .messages import ActuatorOutputs, FlightMode, GimbalAttitude, Topic, VehicleEstimate
from .params import ParameterTable, gains_from_params
from .telemetry import HOME_ALT_M, HOME_LAT_DEG, HOME_LON_DEG, Services

#: ``SeedSequence(seed).spawn(N_STREAMS)`` children, by role (append new roles at the end).
STREAM_ESTIMATOR = 0
N_STREAMS = 2
CONTROL_PERIOD_US = 4_000
COMMANDER_PERIOD_US = 20_000
GIMBAL_PERIOD_US = 20_000
CONTROL_PRIORITY = 10
#: Simulated time 0 as Unix time in lockstep runs (2015-11-01, the thesis's autumn): the
#: signing clock; a real-time run passes the wall clock instead.
DEFAULT_EPOCH_UNIX_US = 1_446_336_000_000_000
#: Armed on the ground, the motors idle at this fraction of the ESC range.
IDLE_FRACTION = 0.1


class PixhawkVehicle:
    """The filming drone on one scheduler (module docstring).

    Parameters
    ----------
    scheduler : Scheduler
    params : VehicleParams
        The airframe (``borgwarner``).
    seed : int
        Run seed; every random component gets its own ``SeedSequence`` child.
    signing : SigningKey, optional
        MAVLink 2 signing on the vehicle's side.
    epoch_unix_us : int
        Unix time of simulated time 0.
    state12 : array_like (12,), optional
        Initial state (NED from home); with ``airborne`` the vehicle starts armed, in GUIDED,
        rotors at hover speed.
    airborne : bool
    noise : EstimateNoise
        The estimate's errors (``EstimateNoise.none()``: the truth).
    latency_us : int
        One-way delay of the datagram link to :attr:`host`.
    """

    def __init__(self, scheduler: Scheduler, params: VehicleParams, *, seed: int = 0,
                 signing: SigningKey | None = None,
                 epoch_unix_us: int = DEFAULT_EPOCH_UNIX_US, state12=None,
                 airborne: bool = False, noise: EstimateNoise = DEFAULT_NOISE,
                 latency_us: int = 0):
        self.scheduler = scheduler
        self.params = params
        streams = np.random.SeedSequence(seed).spawn(N_STREAMS)
        self.plant = Plant(params, state12=state12, hovering=airborne, on_ground=not airborne)
        scheduler.add_world(self.plant)
        self.parameters = ParameterTable()
        self.estimator = NoisyTruthEstimator(np.random.default_rng(streams[STREAM_ESTIMATOR]),
                                             noise)
        self.controller = CascadeController(params, gains_from_params(self.parameters))
        self.commander = Commander(self.parameters)
        self.failsafe = GcsLossFailsafe(s_to_us(self.parameters["FS_GCS_TIMEOUT"]))
        device = GimbalDevice(GimbalLimits.from_params(self.parameters))
        self.gimbal = GimbalManager(device, HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)
        self.actuation = self.plant.actuation
        off = tuple(int(p) for p in self.actuation.motors_off_pwm())
        lo, hi = self.actuation.pwm_min_us, self.actuation.pwm_max_us
        self._off_pwm = off
        self._idle_pwm = (round(lo + IDLE_FRACTION * (hi - lo)),) * 4
        now = scheduler.now_us()
        self.estimate = Topic[VehicleEstimate]("estimate", self.estimator.estimate(
            self.plant.truth()))
        self.actuators = Topic[ActuatorOutputs]("actuators", ActuatorOutputs(now, off, False))
        self.gimbal_attitude = Topic[GimbalAttitude]("gimbal", device.step(0.0, 0.0, 0.0, now))
        if airborne:
            self.commander.armed = True
            self.commander.mode = FlightMode.GUIDED
        if not airborne:
            self.plant.apply_pwm(off)
        self.pipe = DatagramPipe(scheduler, latency_us, names=("vehicle", "gcs"))
        self.services = Services(self.estimate, self.actuators, self.gimbal_attitude,
                                 self.commander, self.failsafe, self.parameters, self.gimbal,
                                 params.battery_v)
        self.mavlink = MavlinkEndpoint(scheduler, self.pipe.a, self.services, signing=signing,
                                       epoch_unix_us=epoch_unix_us)
        self.parameters.subscribe(self._on_param)
        self.control_steps = 0
        self.saturated_steps = 0
        scheduler.every(CONTROL_PERIOD_US, self._control, phase_us=CONTROL_PERIOD_US,
                        priority=CONTROL_PRIORITY, name="pixhawk-control")
        scheduler.every(COMMANDER_PERIOD_US, self._commander, phase_us=COMMANDER_PERIOD_US,
                        priority=CONTROL_PRIORITY + 1, name="pixhawk-commander")
        scheduler.every(GIMBAL_PERIOD_US, self._gimbal, phase_us=GIMBAL_PERIOD_US,
                        priority=CONTROL_PRIORITY + 2, name="pixhawk-gimbal")

    # -- the ground station's end -------------------------------------------------------
    @property
    def host(self):
        """The ground station's end of the MAVLink datagram link (``send(datagram)``,
        ``receive()``, an ``arrival`` signal)."""
        return self.pipe.b

    @property
    def esc_pwm_us(self) -> tuple[int, ...]:
        """The pulses the ESCs are getting."""
        return self.actuators.latest.pwm_us

    # -- tasks ----------------------------------------------------------------------------
    def _control(self, now_us: int) -> None:
        est = self.estimator.estimate(self.plant.truth())
        self.estimate.publish(est)
        guidance = self.commander.step(now_us, est)
        if guidance.spin is Spin.FLY:
            wrench = self.controller.update(est, guidance.setpoint, CONTROL_PERIOD_US * 1e-6)
            pwm, _, saturated = self.actuation.realise(np.array(wrench))
            self.saturated_steps += saturated
        else:
            self.controller.reset()
            pwm, saturated = (self._idle_pwm if guidance.spin is Spin.IDLE
                              else self._off_pwm), False
        self.plant.apply_pwm(pwm)
        self.actuators.publish(ActuatorOutputs(now_us, tuple(pwm), saturated))
        self.control_steps += 1

    def _commander(self, now_us: int) -> None:
        if self.failsafe.check(now_us, self.commander.armed):
            self.commander.gcs_lost(self.estimate.latest)
        self.mavlink.flush_texts()

    def _gimbal(self, now_us: int) -> None:
        self.gimbal_attitude.publish(self.gimbal.step(GIMBAL_PERIOD_US * 1e-6,
                                                      self.estimate.latest))

    def _on_param(self, name: str, value) -> None:
        if name == "FS_GCS_TIMEOUT":
            self.failsafe.set_timeout(s_to_us(value))
        elif name.startswith("MNT_"):
            self.gimbal.device.limits = GimbalLimits.from_params(self.parameters)
        else:
            self.controller.set_gains(gains_from_params(self.parameters))

    # -- reporting ------------------------------------------------------------------------
    def stats(self) -> dict:
        """Counters for the run's JSON (times in simulated seconds)."""
        c, est = self.commander, self.estimate.latest
        return {
            "vehicle": "pixhawk", "preset": self.params.name,
            "armed": c.armed, "mode": c.mode.name, "failsafe": c.failsafe,
            "gcs_failsafe_events": self.failsafe.events,
            "gcs_failsafe_at_s": [t / 1e6 for t in self.failsafe.events_at_us],
            "mode_changes": c.mode_changes,
            "position_ned_m": [round(v, 3) for v in est.pos_ned_m],
            "control_steps": self.control_steps, "saturated_steps": self.saturated_steps,
            "esc_pwm_us": list(self.esc_pwm_us),
            "gimbal_pwm_us": list(self.gimbal_attitude.latest.pwm_us),
            "mavlink": self.mavlink.stats(),
        }
