"""The flight core: one link, the autopilot and the pilot on one ``poll(now_us)``, and its events.

:class:`FlightSession` is clock-agnostic: the real-time loop
(:mod:`groundstation.realtime`) polls it with wall µs, a lockstep flight on the simulation clock.
It is the link's listener: every state the link decodes is answered at once (autopilot, then
``link.send``), and every edge of the flight is published as one typed event
(:mod:`groundstation.events`) to the session's listeners — the recorder, the screen, the JSON
result.  Nothing outside the session detects edges.

A key script starts when the first state arrives (a person also waits for the link to come up).
The session is done when the script is over and the vehicle is settled (landed and disarmed,
killed, in failsafe, or never armed; a script that ends with the vehicle in the air and
no ``duration_s`` lands it first, as Esc does), when the pilot quit (Esc) and settled, at
``duration_s``, when nobody answered within ``peer_timeout_s``, or when stopped from outside.
"Quit now" (:meth:`FlightSession.quit_now`) kills the motors first if they may be running and keeps
answering for :data:`KILL_HOLD_US` so the kill reaches the drone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from protocol.errors import QuadstackError
from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample

from .autopilot import Autopilot, Pilot
from .events import (
    CycleAnswered,
    FlightEnded,
    FlightEvent,
    KeyPressed,
    LinkLost,
    Listener,
    ModeChanged,
    Notice,
    ServoOutputs,
)
from .links.base import LinkHealth, VehicleLink
from .links.transports import TransportClosedError
from .teleop.modes import Mode
from .teleop.pilot import SETTLED, KeyResult, TeleopPilot
from .teleop.script import KeyScript

if TYPE_CHECKING:  # only passed in
    from .loop_timing import LoopTimer

#: After a quit-now kill, keep answering this long so the kill command reaches the drone.
KILL_HOLD_US = 200_000


class FlightSession:
    """A flight from the ground station's side (see the module docstring).

    Parameters
    ----------
    link : VehicleLink
        The session becomes its listener.
    autopilot : Autopilot
        Whose pilot is ``pilot``.
    pilot : Pilot
        A :class:`~groundstation.teleop.pilot.TeleopPilot` for keys (its mode changes are
        published), or any other :class:`~groundstation.autopilot.Pilot`.
    script : KeyScript, optional
        Keys to press (headless); None for an interactive session.
    duration_s : float, optional
        End the session this long after its first poll.
    peer_timeout_s : float, optional
        End it with an error when the vehicle has not answered this long after the first poll.
    link_label : str
        What the link is (a port, a URL), for messages.
    ground_z_m : float
        NED down coordinate of the ground, for the maximum altitude.
    timer : LoopTimer, optional
        Told when each poll starts and each answer is written (real time only).
    """

    def __init__(self, link: VehicleLink, autopilot: Autopilot, pilot: Pilot,
                 script: KeyScript | None = None, *, duration_s: float | None = None,
                 peer_timeout_s: float | None = None, link_label: str = "the vehicle",
                 ground_z_m: float = 0.0, timer: LoopTimer | None = None):
        self.link = link
        self.autopilot = autopilot
        self.pilot = pilot
        self.script = script
        self.timer = timer
        self.link_label = link_label
        self.ground_z_m = ground_z_m
        self.duration_us = None if duration_s is None else round(duration_s * 1e6)
        self.peer_timeout_us = None if peer_timeout_s is None else round(peer_timeout_s * 1e6)
        self.start_us: int | None = None
        self.now_us: int | None = None
        self.script_start_us: int | None = None
        self.keys: list[tuple[int, KeyResult]] = []
        self.timeline: list[tuple[int, Mode, str]] = []
        self.max_alt_m: float | None = None
        self.end_reason: str | None = None
        self.error: str | None = None
        self.last_sample: StateSample | None = None
        #: the motor pulses now: those sent (laptop LQR), or those the vehicle reports
        self.motor_pwm_us: tuple[int, ...] = autopilot.motors_off_pwm_us
        self._listeners: list[Listener] = []
        self._next_press = 0
        self._hold_until_us: int | None = None
        self._landing_after_script = False
        self._ended = False
        self._poll_ns = 0
        link.listener = self
        if isinstance(pilot, TeleopPilot):
            pilot.on_mode = self._on_mode

    # ------------------------------------------------------------------ listeners

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(event)`` for every event from now on."""
        self._listeners.append(listener)

    def publish(self, event: FlightEvent) -> None:
        for listener in self._listeners:
            listener(event)

    # ------------------------------------------------------------------ driving

    def poll(self, now_us: int) -> None:
        """Run everything due at ``now_us``: the link (and through it every answer), the
        script's due key presses, and the end conditions."""
        if self.timer is not None:
            self._poll_ns = self.timer.poll_started()
        if self.start_us is None:
            self.start_us = now_us
        self.now_us = now_us
        try:
            self.link.poll(now_us)
        except TransportClosedError as exc:
            self.stop("peer closed", error=str(exc))
        except QuadstackError as exc:  # a peer the link refuses (its format, its version)
            self.stop("link refused", error=str(exc))
        self._feed_script(now_us)
        self._check_done(now_us)

    def press(self, key: str, now_us: int) -> KeyResult:
        """A key press (interactive, or from the script)."""
        result = self.pilot.press(key, now_us)
        self.keys.append((now_us, result))
        self.publish(KeyPressed(now_us, result))
        return result

    def note(self, text: str, now_us: int | None = None, *, severity: int = 6,
             source: str = "debug") -> None:
        """A line for the flight's log from outside the session (a debug link cut, Ctrl+C)."""
        self.publish(Notice(self._now(now_us), text, severity, source))

    def stop(self, reason: str, *, error: str | None = None) -> None:
        """End the session from outside (Ctrl+C, a closed port); the first reason wins."""
        if self.end_reason is None:
            self.end_reason, self.error = reason, error
        self._check_done(self._now(None))

    def quit_now(self, now_us: int, reason: str) -> None:
        """Stop safely: kill the motors if they may be running (and keep answering for
        :data:`KILL_HOLD_US` so the kill reaches the drone); settled or no link: stop now."""
        if self.end_reason is not None:
            return
        pilot = self.pilot
        if pilot.mode not in SETTLED and self.link.peer_seen and not self.link.lost \
                and isinstance(pilot, TeleopPilot):
            self.press("k", now_us)
            self.press("k", now_us)
            self.publish(Notice(now_us, f"{reason}: motors killed, stopping", 4, "key"))
            self._hold_until_us = now_us + KILL_HOLD_US
        self.stop(reason)

    def health(self, now_us: int | None = None) -> LinkHealth:
        return self.link.health(self._now(now_us))

    @property
    def done(self) -> bool:
        """Over, and a quit-now kill has had its time to reach the drone."""
        return self._ended

    @property
    def script_pressed(self) -> int:
        """How many of the script's presses have been made."""
        return self._next_press

    @property
    def script_done(self) -> bool:
        if self.script is None or self.script_start_us is None or self.now_us is None:
            return False
        return self.now_us - self.script_start_us >= self.script.duration_us

    # ------------------------------------------------------------------ the link's listener

    def on_state(self, sample: StateSample, now_us: int) -> None:
        start_ns = self._poll_ns
        if self.timer is not None:
            start_ns = self.timer.clock_ns()
        command = self.autopilot.answer(sample, now_us)
        if self.link.send(command, now_us) and self.timer is not None:
            self.timer.answered(start_ns)
        self.last_sample = sample
        if isinstance(command, PwmCommand):
            self.motor_pwm_us = command.pwm_us
        alt_m = self.ground_z_m - sample.z_m
        if self.max_alt_m is None or alt_m > self.max_alt_m:
            self.max_alt_m = alt_m
        if self._listeners:
            ref = self.pilot.reference
            self.publish(CycleAnswered(
                now_us, sample, self.motor_pwm_us,
                None if ref is None else tuple(ref.pos_ned_m.tolist()),
                None if ref is None else float(ref.yaw_rad)))

    def on_link_event(self, event: FlightEvent) -> None:
        if isinstance(event, ServoOutputs):
            self.motor_pwm_us = event.pwm_us
        if isinstance(event, LinkLost) and isinstance(self.pilot, TeleopPilot):
            self.publish(event)             # LINK LOST before the mode it causes
            self.pilot.on_link_lost(event.t_us)
            return
        self.publish(event)

    # ------------------------------------------------------------------ internals

    def _on_mode(self, t_us: int, mode: Mode, cause: str, message: str) -> None:
        self.timeline.append((t_us, mode, cause))
        self.publish(ModeChanged(t_us, mode, cause, message))

    def _now(self, now_us: int | None) -> int:
        if now_us is not None:
            return now_us
        return self.now_us if self.now_us is not None else 0

    def _feed_script(self, now_us: int) -> None:
        if self.script is None or self.end_reason is not None:
            return
        if self.script_start_us is None:
            if self.last_sample is None:
                return
            self.script_start_us = now_us
        self._next_press, keys = self.script.due(self._next_press,
                                                 now_us - self.script_start_us)
        for key in keys:
            self.press(key, now_us)

    def _check_done(self, now_us: int) -> None:
        if self._ended:
            return
        if self.end_reason is None:
            start = self.start_us if self.start_us is not None else now_us
            pilot = self.pilot
            script_done = self.script_done
            if pilot.finished and pilot.settled:
                self.end_reason = "script done" if self._landing_after_script else "quit"
            elif script_done and pilot.settled:
                self.end_reason = "script done"
            elif script_done and self.duration_us is None \
                    and not self._landing_after_script and isinstance(pilot, TeleopPilot):
                # nothing more to do and no time limit: land rather than fly on forever
                self._landing_after_script = True
                self.publish(Notice(now_us, "the script is over: landing", 5, "key"))
                self.press("esc", now_us)
                return
            elif self.duration_us is not None and now_us - start >= self.duration_us:
                self.end_reason = "duration"
            elif self.peer_timeout_us is not None and not self.link.peer_seen \
                    and now_us - start >= self.peer_timeout_us:
                self.end_reason = "no answer"
                self.error = (f"no answer from {self.link_label} within "
                              f"{self.peer_timeout_us / 1e6:g} s (is the vehicle running, the "
                              f"baud rate right?)")
            else:
                return
        if self._hold_until_us is not None and now_us < self._hold_until_us:
            return
        self._ended = True
        self.publish(FlightEnded(now_us, self.end_reason, self.pilot.mode, self.error))
