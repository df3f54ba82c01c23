"""One flight: link, autopilot and pilot on one ``poll(now_us)``, and its result.

:class:`FlightSession` is clock-agnostic.  ``quadgs fly --headless --serial`` calls
:meth:`FlightSession.poll` with wall µs in a loop; the lockstep embedded flight schedules it on
the simulation clock against the in-memory serial line of the simulated vehicle; the TUI calls it
from its own loop and forwards key presses with :meth:`FlightSession.press`.  The same bytes and
the same key semantics in every case.

A key script starts when the first state arrives (a person also waits for the link to come up),
and the session is done when the script is over and the vehicle is settled (landed and disarmed,
killed, in failsafe, or never armed), when the pilot quit (Esc) and settled, or at ``duration_s``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.preset import VehicleParams
from protocol.state_packets import StateSample
from protocol.transport import ByteTransport

from .autopilot import Autopilot
from .control.loop import ControlLoop
from .control.lqr import LqrDesign, design_lqr
from .control.predictor import StatePredictor
from .links.health import LinkHealth
from .links.serial_link import SerialLink
from .teleop.modes import Mode
from .teleop.pilot import KeyResult, TeleopPilot
from .teleop.reference import TeleopConfig
from .teleop.script import KeyScript

if TYPE_CHECKING:  # the logs and the timer are only passed in: no pymavlink import here
    from .loop_timing import LoopTimer
    from .telemetry.recorder import FlightRecorder


class FlightSession:
    """A flight from the laptop's side (see the module docstring).

    Parameters
    ----------
    link : SerialLink
        Built with ``on_state=autopilot.on_state_packets``.
    autopilot : Autopilot
        Whose pilot is ``pilot``.
    pilot : TeleopPilot
    script : KeyScript, optional
        Keys to press (headless); None for an interactive session.
    duration_s : float, optional
        End the session this long after its first poll.
    recorder : FlightRecorder, optional
        Writes the flight's logs; :meth:`poll` hands it each poll's news.
    timer : LoopTimer, optional
        Told when each poll starts (the handler it times is wired into ``link``).
    """

    def __init__(self, link: SerialLink, autopilot: Autopilot, pilot: TeleopPilot,
                 script: KeyScript | None = None, *, duration_s: float | None = None,
                 recorder: FlightRecorder | None = None, timer: LoopTimer | None = None):
        self.link = link
        self.recorder = recorder
        self.timer = timer
        self.autopilot = autopilot
        self.pilot = pilot
        self.script = script
        self.duration_us = None if duration_s is None else round(duration_s * 1e6)
        self.start_us: int | None = None
        self.now_us: int | None = None
        self.script_start_us: int | None = None
        self.keys: list[tuple[int, KeyResult]] = []
        self.max_alt_m: float | None = None
        self.end_reason: str | None = None
        self._next_press = 0
        self._was_lost = False
        self._last_sample: StateSample | None = None

    # ------------------------------------------------------------------ driving

    def poll(self, now_us: int) -> None:
        """Run everything due at ``now_us``: the link (and through it the autopilot), the
        LINK LOST notice, and the script's due key presses."""
        if self.timer is not None:
            self.timer.tick()
        if self.start_us is None:
            self.start_us = now_us
        self.now_us = now_us
        self.link.poll(now_us)
        if self.link.lost and not self._was_lost:
            self.pilot.on_link_lost(now_us)
        self._was_lost = self.link.lost
        self._watch_sample()
        self._feed_script(now_us)
        self._check_done(now_us)
        if self.recorder is not None:
            self.recorder.record(self, now_us)

    def press(self, key: str, now_us: int) -> KeyResult:
        """A key press (interactive, or from the script); recorded for the result."""
        result = self.pilot.press(key, now_us)
        self.keys.append((now_us, result))
        return result

    def stop(self, reason: str) -> None:
        """End the session from outside (Ctrl+C, a closed port)."""
        if self.end_reason is None:
            self.end_reason = reason

    def health(self, now_us: int | None = None) -> LinkHealth:
        if now_us is None:
            now_us = self.now_us if self.now_us is not None else 0
        return self.link.health(now_us)

    @property
    def done(self) -> bool:
        return self.end_reason is not None

    @property
    def script_done(self) -> bool:
        if self.script is None or self.script_start_us is None or self.now_us is None:
            return False
        return self.now_us - self.script_start_us >= self.script.duration_us

    # ------------------------------------------------------------------ internals

    def _watch_sample(self) -> None:
        sample = self.autopilot.last_sample
        if sample is None or sample is self._last_sample:
            return
        self._last_sample = sample
        alt_m = self.pilot.config.ground_z_m - sample.z_m
        if self.max_alt_m is None or alt_m > self.max_alt_m:
            self.max_alt_m = alt_m

    def _feed_script(self, now_us: int) -> None:
        if self.script is None:
            return
        if self.script_start_us is None:
            if self._last_sample is None:
                return
            self.script_start_us = now_us
        self._next_press, keys = self.script.due(self._next_press,
                                                 now_us - self.script_start_us)
        for key in keys:
            self.press(key, now_us)

    def _check_done(self, now_us: int) -> None:
        if self.end_reason is not None:
            return
        if self.pilot.finished and self.pilot.settled:
            self.end_reason = "quit"
        elif self.script_done and self.pilot.settled:
            self.end_reason = "script done"
        elif self.duration_us is not None and now_us - self.start_us >= self.duration_us:
            self.end_reason = "duration"

    # ------------------------------------------------------------------ result

    def result(self) -> dict:
        """The ``fly --headless`` JSON object (DESIGN.md §7), plus what helps to read it."""
        now_us = self.now_us if self.now_us is not None else 0
        start_us = self.start_us if self.start_us is not None else now_us
        h = self.link.health(now_us)
        sample = self.autopilot.last_sample

        def rel_s(t_us: int) -> float:
            return round((t_us - start_us) / 1e6, 6)

        refusals = [(t, r) for t, r in self.keys if r.status == "refused"]
        return {
            "final_mode": self.pilot.mode.value,
            "max_alt_m": self.max_alt_m,
            "duration_s": rel_s(now_us),
            "end_reason": self.end_reason,
            "landed": self.pilot.mode is Mode.LANDED,
            "link": link_stats(h, self.link),
            "final_state": None if sample is None else {
                "pos_ned_m": [sample.x_m, sample.y_m, sample.z_m], "armed": sample.armed,
                "failsafe": sample.failsafe},
            "script": None if self.script is None else {
                "text": self.script.text, "presses": len(self.script.presses),
                "pressed": self._next_press, "done": self.script_done,
                "started_s": None if self.script_start_us is None
                else rel_s(self.script_start_us)},
            "timeline": [{"t_s": rel_s(t), "mode": m.value, "cause": c}
                         for t, m, c in self.pilot.timeline],
            "keys": [{"t_s": rel_s(t), "key": r.key, "status": r.status, "message": r.message}
                     for t, r in self.keys],
            "refusals": [{"t_s": rel_s(t), "key": r.key, "reason": r.message}
                         for t, r in refusals],
            "autopilot_decode_errors": self.autopilot.decode_errors,
        }


def link_stats(h: LinkHealth, link: SerialLink) -> dict:
    """The ``link`` block of the result: the DESIGN.md §7 counters first, then the rest."""
    return {
        "sent": h.sent, "acked": h.acked, "lost": h.lost, "crc_errors": h.crc_errors,
        "resyncs": h.serial_resyncs + (h.mcu_resyncs or 0),
        "failsafe_events": h.failsafe_events,
        "format": link.fmt, "states_received": h.states_received,
        "states_missed": h.states_missed, "duplicates": h.duplicates,
        "loss_pct": h.loss_pct, "state_rate_hz": h.state_rate_hz, "rtt_ms": h.rtt_ms,
        "ack_age_ms": h.ack_age_ms,
        "link_lost_events": h.lost_events, "recoveries": h.recoveries,
        "serial_resyncs": h.serial_resyncs, "mcu_resyncs": h.mcu_resyncs,
        "drops": dict(h.drops), "peer_format": h.peer_format,
        "heartbeats_sent": link.heartbeats_sent, "heartbeats_received": h.heartbeats_received,
        "errors_received": h.errors_received, "last_error": h.last_error,
        "mcu": h.as_dict()["mcu"],
    }


def build_session(transport: ByteTransport, params: VehicleParams, *, fmt: str = "binary",
                  script: KeyScript | None = None, duration_s: float | None = None,
                  design: LqrDesign | None = None, config: TeleopConfig | None = None,
                  track=None, predictor: StatePredictor | None = None,
                  recorder: FlightRecorder | None = None,
                  timer: LoopTimer | None = None,
                  command_delay_cycles: int = 1) -> FlightSession:
    """Assemble pilot, control loop, autopilot, link and session on one transport.

    The one place the real-time CLI, the TUI and the lockstep embedded flight build a flight, so
    they fly with the same parts.  ``design`` defaults to the preset's discrete LQR;
    ``predictor`` adds latency compensation over the link's known delay; ``recorder`` logs the
    flight (tlog and serial traffic); ``timer`` measures the control loop's regularity;
    ``command_delay_cycles`` is when an answer takes effect: 1 on the ACK-payload link (a
    ground MCU on a serial port, the embedded nRF24 vehicle), 0 on the embedded ideal link.
    """
    pilot = TeleopPilot(config, track=track)
    loop = ControlLoop(params, design if design is not None else design_lqr(params),
                       predictor=predictor, command_delay_cycles=command_delay_cycles)
    autopilot = Autopilot(loop, pilot, fmt=fmt)
    handler = autopilot.on_state_packets
    if timer is not None:
        handler = timer.wrap(handler)
    if recorder is not None:
        transport = recorder.tap(transport)
        handler = recorder.capture(handler, autopilot, pilot)
    link = SerialLink(transport, handler, fmt=fmt,
                      failsafe_timeout_s=pilot.config.failsafe_timeout_s,
                      expected_rate_hz=float(params.rates.mcu_hz))
    return FlightSession(link, autopilot, pilot, script, duration_s=duration_s,
                         recorder=recorder, timer=timer)
