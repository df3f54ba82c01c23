"""The registry's opener for the embedded vehicle: the simulated drone in this process.

``embedded:nrf24`` (the default) is the whole KTH stack of ``firmware_sim``: plant, sensors,
drone MCU, the emulated nRF24 air, the ground MCU and the 115200-baud USB serial line, whose
laptop end a :class:`~groundstation.links.serial_link.SerialLink` reads exactly as it would a real
port.  ``embedded:ideal`` lets the same state and PWM bytes cross at once
(:mod:`~groundstation.sim.ideal_link`).  Either runs on the simulation clock
(:class:`LockstepClock`): deterministic for a seed, as fast as the CPU allows, or paced to the
wall clock.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from firmware_sim.plant import Plant
from firmware_sim.plant.spikes import SpikeSpec
from firmware_sim.scheduler import Scheduler, Signal, WallPacer, s_to_us
from firmware_sim.vehicle_options import N_STREAMS, STREAM_SPIKES, spike_train
from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.pwm_key import read_pwm_key
from protocol.wire_format import WireFormat

from ..commands import SetpointCommand
from ..control.predictor import ack_payload_delay_s
from ..links.cut import LinkCut
from ..links.registry import LinkRequest, OpenedLink, SimVehicle
from ..links.serial_link import SerialLink
from ..links.serial_open import open_traffic_log, pwm_signer, refuse_pwm_key
from ..teleop.gimbal import AimLimits
from .ideal_link import Handover, IdealLink, IdealVehicle

#: How often the ground station's timers run (LINK LOST, heartbeats, keys) besides the polls
#: when bytes land, simulated µs.
TIMER_POLL_US = 5_000
#: How far the scheduler runs between checks of "is the session done", simulated µs.
CHUNK_US = 50_000
#: A flight with no duration still ends: scripts plus landing fit well inside this.
DEFAULT_LIMIT_S = 600.0


class LockstepClock:
    """Time for a vehicle in this process: its scheduler (see the module docstring).

    Parameters
    ----------
    scheduler : Scheduler
    arrival : Signal or Handover
        Fires (a kernel signal: the session is polled in an event of its own) or rings (the
        ideal link's handover: polled at once) when the vehicle's bytes land at the ground
        station.
    timer_period_us : int or None
        Also poll it this often, for a link with timers of its own (LINK LOST, heartbeats);
        None polls only on arrivals (the ideal link: states every cycle, no timers).
    pacer : WallPacer, optional
        Pace the run to the wall clock.
    touches_world : bool
        Whether the session's polls may touch the plant directly (the vehicle's end of the
        link does its own work in events of its own otherwise, and the kernel need not bring
        the plant up to date for a poll; see :mod:`firmware_sim.scheduler`).
    """

    realtime = False
    clock_ns = None

    def __init__(self, scheduler: Scheduler, arrival: Signal | Handover, *,
                 timer_period_us: int | None = TIMER_POLL_US, pacer: WallPacer | None = None,
                 touches_world: bool = True):
        self.scheduler = scheduler
        self.touches_world = touches_world
        self.arrival = arrival
        self.timer_period_us = timer_period_us
        self.pacer = pacer

    def now_us(self) -> int:
        return self.scheduler.now_us()

    def attach(self, session) -> None:
        poll = session.poll
        scheduler, arrival = self.scheduler, self.arrival
        world = self.touches_world
        if isinstance(arrival, Handover):
            arrival.connect(poll)
        else:
            def on_arrival():
                while True:
                    yield arrival
                    poll(scheduler.now_us())

            scheduler.spawn(on_arrival(), priority=5, name="gs-arrival", world=world)
        if self.timer_period_us is not None:
            scheduler.every(self.timer_period_us, poll, priority=6, name="gs-timers",
                            world=world)

    def every(self, period_us: int, fn: Callable[[int], object]) -> None:
        """Run ``fn(now_us)`` every ``period_us`` of simulated time (after the vehicle's own
        events of the same instant)."""
        self.scheduler.every(int(period_us), fn, priority=7, name="flight-task")

    def run(self, session, *, limit_s: float | None = None,
            service: Callable[[int], None] | None = None, wake_fds=()) -> None:
        """Run the vehicle and the session until the session is done or ``limit_s`` (then
        the session is stopped with "time limit")."""
        sched = self.scheduler
        limit_us = s_to_us(DEFAULT_LIMIT_S if limit_s is None else limit_s)
        while not session.done and sched.now_us() < limit_us:
            sched.run_until(min(sched.now_us() + CHUNK_US, limit_us), self.pacer)
        if not session.done:
            session.stop("time limit")


def build_vehicle(scheduler: Scheduler, params: VehicleParams, fmt: WireFormat,
                  sim: SimVehicle, *, auth_key: bytes | None = None):
    """The embedded Arduino vehicle with the flight's options (one place to change them);
    ``auth_key``: the drone accepts only commands signed with it."""
    from firmware_sim.vehicle import ArduinoVehicle  # its radio and MCUs: nRF24 flights only

    extra = {} if sim.rate_cutoff_hz is None else {"rate_cutoff_hz": sim.rate_cutoff_hz}
    return ArduinoVehicle(scheduler, params, fmt=fmt, data_rate=sim.data_rate, loss=sim.loss,
                          seed=sim.seed, failsafe_timeout_s=sim.failsafe_timeout_s,
                          serial_byte_error_rate=sim.serial_garble, state12=sim.state12,
                          airborne=sim.state12 is not None, estimator=sim.estimator,
                          rig=sim.rig, spikes=_spike_spec(sim), auth_key=auth_key, **extra)


def _spike_spec(sim: SimVehicle) -> SpikeSpec | None:
    return None if sim.spikes is None else SpikeSpec.parse(sim.spikes)


def open_embedded(target: str, request: LinkRequest) -> OpenedLink:
    """``embedded:nrf24`` (the default) or ``embedded:ideal`` (see the module docstring).

    Raises
    ------
    ConfigError
        An unknown link, or options the ideal link does not have.
    """
    which = target or "nrf24"
    try:
        opener = EMBEDDED_LINKS[which]
    except KeyError:
        raise ConfigError(f"unknown embedded link {which!r} "
                          f"({' or '.join(EMBEDDED_LINKS)})", key="--link") from None
    return opener(request, request.sim or SimVehicle(),
                  WireFormat(request.fmt or WireFormat.BINARY), Scheduler(),
                  WallPacer() if request.realtime else None)


def _open_ideal(request: LinkRequest, sim: SimVehicle, fmt: WireFormat, scheduler: Scheduler,
                pacer: WallPacer | None) -> OpenedLink:
    if sim.estimator != "truth":
        raise ConfigError(f"{sim.estimator} needs --link nrf24 (the ideal link reports the "
                          "plant's true state)", key="--estimator")
    refuse_pwm_key(request, "the ideal link has no radio (use --link nrf24)")
    params = request.params
    plant = Plant(params, state12=sim.state12, hovering=sim.state12 is not None,
                  on_ground=sim.state12 is None, rig=sim.rig,
                  spikes=spike_train(_spike_spec(sim), params,
                                     np.random.SeedSequence(sim.seed).spawn(N_STREAMS)[
                                         STREAM_SPIKES]))
    scheduler.add_world(plant)
    link = IdealLink(fmt=fmt)
    vehicle = IdealVehicle(scheduler, plant, link, armed=sim.state12 is not None)
    return OpenedLink(link, f"embedded vehicle ({params.name}, ideal link)",
                      LockstepClock(scheduler, link.arrival, timer_period_us=None, pacer=pacer,
                                    touches_world=False),
                      command_delay_cycles=0, vehicle=vehicle)


def _open_nrf24(request: LinkRequest, sim: SimVehicle, fmt: WireFormat, scheduler: Scheduler,
                pacer: WallPacer | None) -> OpenedLink:
    params = request.params
    # the drone is given the same key file (the counter is the ground station's own)
    auth_key = None if request.pwm_key is None else read_pwm_key(request.pwm_key)
    signer = pwm_signer(request)
    vehicle = build_vehicle(scheduler, params, fmt, sim, auth_key=auth_key)
    if sim.cut_link_at_s is not None:
        vehicle.air.cut(s_to_us(sim.cut_link_at_s))
    traffic = open_traffic_log(request)
    cut = LinkCut(vehicle.host) if request.debug_cut else None
    link = SerialLink(cut or vehicle.host, fmt=fmt,
                      failsafe_timeout_s=sim.failsafe_timeout_s,
                      expected_rate_hz=float(params.rates.mcu_hz), traffic=traffic,
                      signer=signer)
    return OpenedLink(link, f"embedded vehicle ({params.name}, nRF24 {sim.data_rate}"
                            f"{', signed commands' if signer else ''})",
                      LockstepClock(scheduler, vehicle.host.arrival, pacer=pacer,
                                    touches_world=False),
                      command_delay_cycles=1,
                      predictor_delay_s=ack_payload_delay_s(params, fmt, sim.data_rate),
                      cut=cut, vehicle=vehicle,
                      closers=[traffic.close] if traffic is not None else [])


def _open_pixhawk(request: LinkRequest, sim: SimVehicle, fmt: WireFormat, scheduler: Scheduler,
                  pacer: WallPacer | None) -> OpenedLink:
    """The Pixhawk-class vehicle over MAVLink, its datagrams carried in memory."""
    refuse_pwm_key(request, "a MAVLink vehicle signs with --signing-key")
    if sim.rig is not None or sim.spikes is not None:
        raise ConfigError("--rig and --spikes are for the Arduino drone (embedded:nrf24 or "
                          "embedded:ideal)", key="--rig")
    # pymavlink and the Pixhawk's firmware load only for this link: the others start without
    from firmware_sim.pixhawk import EstimateNoise, PixhawkVehicle
    from firmware_sim.pixhawk.vehicle import DEFAULT_EPOCH_UNIX_US
    from protocol.mavlink import SigningKey

    from ..links.mavlink_link import STATE_PERIOD_US, MavlinkLink
    from ..links.mavlink_open import mavlink_traffic_log

    signing = SigningKey.read(request.signing_key) if request.signing_key else None
    noise = EstimateNoise.none() if sim.estimator == "truth" else EstimateNoise()
    vehicle = PixhawkVehicle(scheduler, request.params, seed=sim.seed, signing=signing,
                             state12=sim.state12, airborne=sim.state12 is not None,
                             noise=noise)
    traffic = mavlink_traffic_log(request)
    link = MavlinkLink(vehicle.host, signing=signing, epoch_us=DEFAULT_EPOCH_UNIX_US,
                       traffic=traffic)
    return OpenedLink(link, f"embedded Pixhawk ({request.params.name}, MAVLink"
                            f"{', signed' if signing else ''})",
                      LockstepClock(scheduler, vehicle.host.arrival, pacer=pacer),
                      command_delay_cycles=0, vehicle=vehicle, commands=SetpointCommand,
                      gimbal=AimLimits(), state_period_us=STATE_PERIOD_US)


#: The embedded links, by the target of their ``embedded:`` URL.
EMBEDDED_LINKS = {"nrf24": _open_nrf24, "ideal": _open_ideal, "pixhawk": _open_pixhawk}
LINKS = tuple(EMBEDDED_LINKS)
