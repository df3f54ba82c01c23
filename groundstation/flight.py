"""One flight builder, for lockstep and real time: a link URL in, a flight session wired up.

``quadgs fly`` (TUI and headless, any link), ``quadgs sim`` and the tests all build their flights
here, so every flight flies with the same parts: the link the URL means (the registry of
:mod:`groundstation.links.registry`), the discrete LQR of the preset (latency compensation over
the link's known delay), the pilot (the keyboard's by default), the session, the telemetry log,
and the link's clock: the wall clock for a port, the simulation's scheduler for the embedded
vehicle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from protocol.preset import VehicleParams, load_preset
from protocol.pwm import PwmCommand
from protocol.wire_format import WireFormat

from .autopilot import Autopilot, Pilot
from .commands import SetpointCommand
from .control.loop import ControlLoop
from .control.lqr import design_for_controller
from .control.predictor import StatePredictor
from .links.registry import LinkRequest, OpenedLink, SimVehicle, open_link
from .loop_timing import LoopTimer
from .offboard import OffboardAutopilot
from .result import session_result
from .session import FlightSession
from .teleop.gimbal import GimbalAim
from .teleop.pilot import TeleopPilot
from .teleop.reference import TeleopConfig
from .teleop.script import KeyScript

#: Nobody answering a real-time link this long ends the flight with an error, s.
DEFAULT_PEER_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class FlightSpec:
    """What to fly and how.

    Attributes
    ----------
    url : str
        The link (see :mod:`groundstation.links.registry`): a port or pyserial URL,
        ``pty:`` (a quadsim child), ``embedded:nrf24`` or ``embedded:ideal``.
    preset : str
        A shipped preset name or a preset TOML path.
    fmt : WireFormat or None
        Pin the wire format; None follows the peer.
    baud : int
    sim : SimVehicle or None
        The simulated vehicle's options (refused by real links).
    realtime : bool
        Pace an in-process simulated vehicle to the wall clock.
    script : KeyScript or None
    duration_s : float or None
    peer_timeout_s : float or None
        Real-time links only.
    log_path : Path or None
        Record the telemetry (and the link's own logs beside it) here.
    controller : str
        ``lqr``, ``lqr-i`` or ``lqr-c`` (:func:`~groundstation.control.lqr.design_for_controller`).
    latency_comp : bool
        Predict over the link's known delay.
    debug_cut : bool
        Put the debug cut switch under the link.
    signing_key : Path or None
        MAVLink signing key file.
    pwm_key : Path or None
        PWM authentication key file (the nRF24 link's signed commands).
    teleop : TeleopConfig or None
    """

    url: str = "embedded:nrf24"
    preset: str = "kth"
    fmt: WireFormat | None = None
    baud: int = 115_200
    sim: SimVehicle | None = None
    realtime: bool = False
    script: KeyScript | None = None
    duration_s: float | None = None
    peer_timeout_s: float | None = DEFAULT_PEER_TIMEOUT_S
    log_path: Path | None = None
    controller: str = "lqr"
    latency_comp: bool = True
    debug_cut: bool = False
    signing_key: Path | None = None
    pwm_key: Path | None = None
    teleop: TeleopConfig | None = field(default=None, compare=False)

    def build(self) -> Flight:
        """The flight (:func:`build_flight` with the keyboard's pilot)."""
        return build_flight(self)


@dataclass
class Flight:
    """A built flight: its session, the opened link, the recorder (see :func:`build_flight`)."""

    spec: FlightSpec
    params: VehicleParams
    session: FlightSession
    opened: OpenedLink
    recorder: object | None = None
    wall_s: float | None = None
    _closed: bool = False

    @property
    def clock(self):
        return self.opened.clock

    def run(self, *, limit_s: float | None = None, service=None,
            wake_fds: tuple[int, ...] = ()) -> None:
        """Fly until the session is done (see the link's clock); a real-time loop also wakes
        when ``wake_fds`` (besides the link's own) become readable."""
        t0 = time.perf_counter()
        try:
            self.opened.clock.run(self.session, limit_s=limit_s, service=service,
                                  wake_fds=(*self.opened.input_fds, *wake_fds))
        finally:
            self.wall_s = time.perf_counter() - t0

    def close(self, reason: str = "stopped") -> None:
        """End the session, close the log and the link (and what it holds: a child process);
        each step runs even if an earlier one fails."""
        if self._closed:
            return
        self._closed = True
        try:
            self.session.stop(reason)
        finally:
            try:
                if self.recorder is not None:
                    self.recorder.close()
            finally:
                self.opened.close()

    def log_paths(self) -> dict | None:
        """The flight's log files that exist (tlog, the link's own logs)."""
        tlog = self.spec.log_path
        if tlog is None:
            return None
        out = {"tlog": str(tlog)}
        for key, suffix in (("traffic", "serial.log"), ("mavlink", "mavlink.tlog"),
                            ("quadsim", "quadsim.log")):
            path = tlog.with_name(f"{tlog.stem}.{suffix}")
            if path.exists():
                out[key] = str(path)
        return out

    def result(self) -> dict:
        """The ``fly`` result (DESIGN.md §7) with what was flown and where the logs are."""
        out = session_result(self.session)
        out.update({"preset": self.params.name, "vehicle": self.opened.label,
                    "url": self.spec.url, "log": self.log_paths()})
        vehicle = self.opened.vehicle
        if vehicle is not None:  # simulated in this process: the truth is known
            out["seed"] = (self.spec.sim.seed if self.spec.sim is not None else 0)
            out["true_final_pos_ned_m"] = [float(v) for v in vehicle.plant.x[9:12]]
            out["true_on_ground"] = bool(vehicle.plant.on_ground)
        if not self.opened.clock.realtime and self.wall_s:
            out["sim_rtf"] = out["duration_s"] / self.wall_s
        if self.opened.summary is not None:
            out["vehicle_summary"] = self.opened.summary()
        return out


def build_flight(spec: FlightSpec, *, pilot: Pilot | None = None,
                 params: VehicleParams | None = None) -> Flight:
    """Open the link, choose the autopilot it needs, wire pilot, session and recorder.

    ``pilot`` defaults to the keyboard's :class:`~groundstation.teleop.pilot.TeleopPilot`
    (with the camera's keys when the vehicle has a gimbal); ``params`` to
    ``load_preset(spec.preset)``.  The autopilot is the one the link's commands call for
    (:data:`AUTOPILOTS`): the laptop's LQR for a link that carries motor pulses, set-points for
    a vehicle that flies itself.

    Raises
    ------
    ConfigError
        A preset, link or log that cannot be used (nothing is left open).
    """
    params = params if params is not None else load_preset(
        spec.preset, setup=spec.sim.setup if spec.sim is not None else None)
    opened = open_link(spec.url, LinkRequest(
        params=params, fmt=spec.fmt, baud=spec.baud, sim=spec.sim,
        log_path=spec.log_path, realtime=spec.realtime, debug_cut=spec.debug_cut,
        signing_key=spec.signing_key, pwm_key=spec.pwm_key))
    try:
        if pilot is None:
            aim = GimbalAim(opened.gimbal) if opened.gimbal is not None else None
            pilot = TeleopPilot(spec.teleop, gimbal=aim)
        autopilot = AUTOPILOTS[opened.commands](params, spec, opened, pilot)
        recorder = None
        if spec.log_path is not None:
            from .telemetry.recorder import FlightRecorder  # pymavlink: only logged flights

            recorder = FlightRecorder(spec.log_path, mode=pilot.mode)
    except BaseException:
        opened.close()
        raise
    realtime = opened.clock.realtime
    period_us = opened.state_period_us or params.rates.mcu_period_us
    timer = LoopTimer(period_us, clock_ns=opened.clock.clock_ns) if realtime else None
    ground_z_m = pilot.config.ground_z_m if isinstance(pilot, TeleopPilot) else 0.0
    session = FlightSession(opened.link, autopilot, pilot, spec.script,
                            duration_s=spec.duration_s,
                            peer_timeout_s=spec.peer_timeout_s if realtime else None,
                            link_label=opened.label, ground_z_m=ground_z_m, timer=timer)
    opened.clock.attach(session)
    if recorder is not None:
        if realtime:  # the session clock starts with the wall clock: real timestamps
            recorder.set_epoch(time.time_ns() // 1000 - opened.clock.now_us())
        session.subscribe(recorder)
    return Flight(spec, params, session, opened, recorder)


def _laptop_lqr(params: VehicleParams, spec: FlightSpec, opened: OpenedLink,
                pilot: Pilot) -> Autopilot:
    """The laptop computes the pulses: the preset's LQR, latency compensation over the link's
    known delay."""
    design = design_for_controller(params, spec.controller)
    predictor = None
    if spec.latency_comp and opened.predictor_delay_s:
        predictor = StatePredictor(design.model, opened.predictor_delay_s)
    loop = ControlLoop(params, design, predictor=predictor,
                       command_delay_cycles=opened.command_delay_cycles)
    return Autopilot(loop, pilot)


def _offboard(params: VehicleParams, spec: FlightSpec, opened: OpenedLink,
              pilot: Pilot) -> OffboardAutopilot:
    """The vehicle flies itself: the pilot's set-points (and the camera's aim) go to it."""
    aim = pilot.gimbal if isinstance(pilot, TeleopPilot) else None
    return OffboardAutopilot(params, pilot, gimbal=aim)


#: The autopilot each kind of command calls for (``OpenedLink.commands``).
AUTOPILOTS = {PwmCommand: _laptop_lqr, SetpointCommand: _offboard}
