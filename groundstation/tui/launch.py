"""``quadgs fly`` (and plain ``quadgs``): the TUI flying the embedded drone or a serial port.

By default the embedded simulated drone is started as a child process (``quadsim --vehicle
arduino --pty``, :mod:`groundstation.tui.child`) and flown over its pty exactly as hardware would
be; ``--serial PORT|URL`` flies a real ground MCU instead.  The flight session runs in its own
thread on the wall clock (:class:`~groundstation.tui.backend.RealtimeBackend`); the app only
draws and forwards keys.

Every flight is recorded: ``--log FILE.tlog`` (default ``runs/<time>.tlog``), the serial
traffic log beside it (``FILE.serial.log``) and, for the embedded drone, quadsim's own summary
(``FILE.quadsim.log``).  However the app ends (Esc, Ctrl+C, a closed terminal, an exception) the
control thread is stopped after cutting safely, the logs are closed and the child is reaped.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from protocol.errors import ConfigError
from protocol.preset import load_preset

from ..cli.common import write_json
from ..control.lqr import design_lqr
from ..control.predictor import StatePredictor
from ..links.transports import open_serial
from ..loop_timing import LoopTimer, timing_line
from ..session import build_session
from ..telemetry.recorder import FlightRecorder, default_log_path
from .backend import LinkCut, RealtimeBackend
from .child import VehicleChild, quadsim_argv

#: quadsim's default nRF24 data rate: what the latency compensation predicts over.
EMBEDDED_DATA_RATE = "1M"
#: The interpreter's thread switch interval while the TUI runs (Python's default is 5 ms): the
#: control thread waiting for the GIL behind a redraw gets it back within about this long.
SWITCH_INTERVAL_S = 0.001


def check_args(args: argparse.Namespace) -> None:
    """Refuse what the TUI cannot fly, before anything starts."""
    if getattr(args, "mavlink", None):
        raise ConfigError("MAVLink (Pixhawk-class) vehicles are not available yet (issue 6/7); "
                          "fly the embedded drone (no option) or a ground MCU with --serial")
    if args.link == "ideal":
        raise ConfigError("the TUI flies the embedded drone over its emulated nRF24 link "
                          "(quadsim); --link ideal is for --headless flights", key="--link")
    if args.serial is not None and getattr(args, "loss", None):
        raise ConfigError("--loss sets the embedded drone's radio; a real link has its own",
                          key="--loss")


@dataclass
class Flight:
    """Everything one TUI flight holds; :meth:`close` releases it all, in a safe order."""

    backend: RealtimeBackend
    recorder: FlightRecorder
    transport: object
    child: VehicleChild | None
    label: str
    log_path: Path

    @property
    def session(self):
        return self.backend.session

    def close(self, reason: str = "stopped") -> None:
        """Cut safely and stop the control thread, close the logs and the port, reap the
        child (each step runs even if an earlier one fails)."""
        try:
            self.backend.close(reason)
        finally:
            try:
                self.recorder.close(self.session)
            finally:
                try:
                    self.transport.close()
                finally:
                    if self.child is not None:
                        self.child.stop()


def start_flight(args: argparse.Namespace) -> Flight:
    """Start the vehicle (or open the port), build the session and its backend (not started).

    Raises
    ------
    ConfigError
        Bad options, a log that cannot be written, a vehicle that does not start, a port that
        does not open (nothing is left running).
    """
    check_args(args)
    params = load_preset(args.preset)
    log_path = Path(args.log) if getattr(args, "log", None) else default_log_path()
    design = design_lqr(params)
    recorder = FlightRecorder(log_path)
    child = transport = None
    try:
        if args.serial is None:
            child = VehicleChild.start(
                quadsim_argv(preset=args.preset, fmt=args.fmt, seed=args.seed,
                             loss=getattr(args, "loss", None),
                             extra=("--estimator", getattr(args, "estimator", "kf"))),
                stderr_path=log_path.with_name(log_path.stem + ".quadsim.log"))
            url, predictor = child.endpoint, _embedded_predictor(params, args.fmt, design)
            label = f"embedded quadsim ({params.name}, nRF24 {EMBEDDED_DATA_RATE}) on {url}"
        else:
            url, predictor = args.serial, None
            label = f"{url} @ {args.baud} baud"
        transport = open_serial(url, args.baud)
        cut, timer = LinkCut(transport), LoopTimer()
        session = build_session(cut, params, fmt=args.fmt, script=args.key_script,
                                duration_s=args.duration, design=design, predictor=predictor,
                                recorder=recorder, timer=timer)
    except BaseException:
        recorder.close()
        if transport is not None:
            transport.close()
        if child is not None:
            child.stop()
        raise
    backend = RealtimeBackend(session, url=url, cut=cut, timer=timer,
                              peer_timeout_s=args.peer_timeout)
    recorder.set_epoch(time.time_ns() // 1000 - backend.now_us())  # tlog stamps: real time
    return Flight(backend, recorder, transport, child, label, log_path)


def run(args: argparse.Namespace) -> int:
    """Fly in the TUI; returns the exit status (2 when the link failed)."""
    from .app import GroundStationApp

    flight = start_flight(args)
    backend = flight.backend
    app = GroundStationApp(backend, vehicle_label=f"{flight.label}  log {flight.log_path}",
                           handle_signals=True)
    previous_switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    quiet_gc()
    try:
        backend.start()
        app.run()
    finally:
        sys.setswitchinterval(previous_switch)
        gc.unfreeze()
        flight.close("interrupted")
    if backend.exception is not None:
        raise backend.exception
    result = flight_result(flight)
    _report(result, args, flight.child)
    return 2 if backend.error is not None else 0


def quiet_gc() -> None:
    """Keep the garbage collector from stalling the control thread.

    A full collection walks every object in the process with the GIL held: with textual's
    widgets, numpy, scipy and pymavlink loaded that took up to 150 ms here, i.e. 15 missed
    control cycles.  What exists now lives for the whole flight, so it is moved out of the
    collector's sight (``gc.freeze``); the young generations still collect as usual.
    """
    gc.collect()
    gc.freeze()


def flight_result(flight: Flight) -> dict:
    """The ``fly`` result (DESIGN.md §7) plus loop timing and where the logs are."""
    child, session = flight.child, flight.session
    result = session.result()
    result.update({
        "preset": session.autopilot.loop.params.name,
        "serial": None if child else flight.backend.url,
        "vehicle": "embedded quadsim" if child else flight.backend.url,
        "error": flight.backend.error, "loop_timing": flight.backend.driver.timer.summary(),
        "log": {"tlog": str(flight.log_path), "traffic": str(flight.recorder.traffic_path),
                "quadsim": None if child is None else str(child.stderr_path)}})
    return result


def _embedded_predictor(params, fmt: str, design) -> StatePredictor:
    # the embedded drone's link is known exactly: compensate its ACK-payload delay, as the
    # lockstep embedded flight does
    from ..control.predictor import ack_payload_delay_s

    return StatePredictor(design.model, ack_payload_delay_s(params, fmt, EMBEDDED_DATA_RATE))


def _report(result: dict, args: argparse.Namespace, child: VehicleChild | None) -> None:
    """The closing lines on the terminal (which may be gone after a hang-up)."""
    from ..cli.fly import summary_line

    try:
        write_json(result, args.json)
        if args.json != "-":
            print(summary_line(result))
            print(timing_line(result["loop_timing"]))
            logs = result["log"]
            print("log: " + ", ".join(v for v in logs.values() if v))
            if child is not None and child.summary():
                print(child.summary())
        if result["error"]:
            print(f"quadgs: error: {result['error']}", file=sys.stderr)
    except OSError:
        pass  # no terminal left to tell (SIGHUP): the logs have it all
