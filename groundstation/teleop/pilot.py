"""The keyboard pilot: key presses and reported state in, setpoints and commands out.

:class:`TeleopPilot` implements the autopilot's ``Pilot`` protocol.  It is UI-free and
clock-agnostic: the TUI, ``quadgs fly --headless --keys`` and the lockstep tests drive the very
same object with :meth:`TeleopPilot.press` and the autopilot's calls, each with ``now_us`` from
their own clock.  Where an input leads is :mod:`groundstation.teleop.modes`; what it does to the
reference is :mod:`groundstation.teleop.reference`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from protocol.state_packets import StateSample

from ..control.reference import FlatPoint
from ..control.trajectory import Ellipse
from .gimbal import GimbalAim
from .keymap import GIMBAL, KEYMAP, Action, canonical_key
from .modes import AIRBORNE, RESUME, RESUME_MODE, Event, Mode, Refusal, transition
from .reference import Shaper, TeleopConfig

#: Motors-off modes in which a session may end (ARMED and LINK_LOST are on their way elsewhere).
SETTLED = frozenset({Mode.DISARMED, Mode.LANDED, Mode.KILL, Mode.FAILSAFE})
#: How long a landed drone may keep reporting armed before we stop waiting for the disarm.
DISARM_WAIT_US = 2_000_000

_ENTRY_MESSAGE = {
    Mode.ARMED: "arming: waiting for the drone to report armed",
    Mode.FLYING: "flying",
    Mode.HOVER: "hover: holding position",
    Mode.TRACK: "tracking the ellipse (H to take over)",
    Mode.LANDING: "landing",
    Mode.LANDED: "landed: motors off",
    Mode.KILL: "motors killed",
    Mode.LINK_LOST: "LINK LOST: no state from the drone",
    Mode.FAILSAFE: "drone in failsafe: press T to re-arm",
    Mode.DISARMED: "disarmed",
}


@dataclass(frozen=True)
class KeyResult:
    """What a key press did.

    Attributes
    ----------
    key : str
        The key as given.
    status : str
        ``"ok"``, ``"refused"`` (``message`` says why), ``"confirm"`` (a kill waiting for its
        confirmation) or ``"unknown"`` (not a pilot key).
    message : str
        One line for a status bar.
    mode : Mode
        The mode after the press.
    """

    key: str
    status: str
    message: str
    mode: Mode

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@functools.cache
def kth_ellipse() -> Ellipse:
    """The KTH thesis's test track (20 m x 10 m, 2 m/s, two laps) from the origin."""
    return Ellipse(np.zeros(3))


class TeleopPilot:
    """Mode machine + reference shaping behind the keys (see :mod:`~groundstation.teleop.keymap`).

    Parameters
    ----------
    config : TeleopConfig
    track : object, optional
        What R flies: anything with ``sample(t_s) -> FlatPoint``, ``duration_s()`` and
        ``relative``; a relative track is flown from the hover point (its ``sample(0)`` is put
        there) at the pilot's heading, another as it is.  The KTH ellipse by default
        (:attr:`track`).
    gimbal : GimbalAim, optional
        For a vehicle with a camera gimbal: the arrow keys and G aim it.

    Attributes
    ----------
    mode : Mode
    reference : FlatPoint or None
        The last setpoint given to the autopilot (None: motors off).
    last_refusal, last_message : str or None
        The last refusal reason, and the last one-line status message (refusals included).
    quit_requested, finished : bool
        Esc was pressed; and the pilot has since reached a motors-off mode.
    timeline : list of (int, Mode, str)
        Mode changes: time (µs), new mode, and the key or event that caused it.
    last_sample : StateSample or None
    gimbal : GimbalAim or None
        The camera's aim (None: no gimbal; its keys are refused).
    on_mode : callable or None
        Told of every mode change as ``on_mode(t_us, mode, cause, message)`` (the session
        publishes it); ``message`` is the one-line news for a status bar.
    """

    def __init__(self, config: TeleopConfig | None = None, *, track=None,
                 gimbal: GimbalAim | None = None):
        self.config = config or TeleopConfig()
        self.gimbal = gimbal
        self.shaper = Shaper(self.config)
        self.mode = Mode.DISARMED
        self.reference: FlatPoint | None = None
        self.last_refusal: str | None = None
        self.last_message: str | None = None
        self.quit_requested = False
        self.finished = False
        self.timeline: list[tuple[int, Mode, str]] = []
        self.last_sample: StateSample | None = None
        self.on_mode = None
        # built now, not at the first R: tabulating the ellipse takes ~0.1 s, a real-time
        # loop's worth of missed cycles
        self.track = track if track is not None else kth_ellipse()
        self._track_t0_us = 0
        self._track_origin = np.zeros(3)
        self._mode_since_us = 0
        self._interrupted = Mode.DISARMED
        self._kill_until_us: int | None = None
        self._landed_since_us: int | None = None
        self._last_sample_us: int | None = None
        self._observed: StateSample | None = None
        self._taking_off = False
        self._first_sample = True

    # ------------------------------------------------------------------ keys

    def press(self, key: str, now_us: int) -> KeyResult:
        """One key press at ``now_us`` (a held key is many presses)."""
        name = canonical_key(key)
        if name is None:
            return self._result(key, "unknown", f"{key!r} is not a pilot key")
        action = KEYMAP[name]
        pending = self._kill_until_us is not None and now_us <= self._kill_until_us
        self._kill_until_us = None  # any key answers (or cancels) a pending kill
        if action in (Action.KILL, Action.CONFIRM) and pending:
            self._apply(Action.KILL, now_us, name)
            return self._result(key, "ok", _ENTRY_MESSAGE[Mode.KILL])
        if action is Action.KILL:
            self._kill_until_us = now_us + int(self.config.kill_confirm_s * 1e6)
            return self._result(key, "confirm", f"kill the motors? press K again (or Y) "
                                                f"within {self.config.kill_confirm_s:g} s")
        if action is Action.CONFIRM:
            return self._refuse(key, "nothing to confirm")
        if action in GIMBAL:
            if self.gimbal is None:
                return self._refuse(key, "this vehicle has no gimbal")
            self.last_message = self.gimbal.apply(action)
            return self._result(key, "ok", self.last_message)
        if action is Action.QUIT:
            self.quit_requested = True
        before = self.mode
        outcome = self._apply(action, now_us, name)
        if isinstance(outcome, Refusal):
            return self._refuse(key, outcome.reason)
        self._key_effect(action)
        self._check_finished()
        message = _ENTRY_MESSAGE[self.mode] if self.mode is not before else self._step_message()
        self.last_message = message
        return self._result(key, "ok", message)

    def on_link_lost(self, now_us: int) -> None:
        """The link declared LINK LOST (the pilot notices the return with the next state)."""
        self._apply(Event.LINK_LOST, now_us, Event.LINK_LOST.value)

    # ------------------------------------------------------------------ Pilot protocol

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        self._observe(now_us, sample)
        mode = self.mode
        if mode in (Mode.FLYING, Mode.HOVER, Mode.LANDING):
            self.shaper.advance(now_us)
            point = self.shaper.point()
        elif mode is Mode.TRACK:
            point = self._track_point(now_us)
        else:
            point = None
        self.reference = point
        return point

    def command(self, now_us: int, sample: StateSample) -> str:
        self._observe(now_us, sample)
        mode = self.mode
        if mode is Mode.ARMED:
            return "arm"
        if mode is Mode.KILL:
            return "kill"
        if mode in (Mode.LANDED, Mode.DISARMED) and sample.armed:
            return "disarm"
        return "none"

    # ------------------------------------------------------------------ for sessions and UIs

    @property
    def settled(self) -> bool:
        """Motors off for good: disarmed, landed (and disarm confirmed), killed or failsafe."""
        if self.mode not in SETTLED:
            return False
        if self.mode in (Mode.LANDED, Mode.DISARMED) and self.last_sample is not None \
                and self.last_sample.armed:
            waited = (self._last_sample_us or 0) - self._mode_since_us
            return self.mode is Mode.LANDED and waited >= DISARM_WAIT_US
        return True

    # ------------------------------------------------------------------ internals

    def _observe(self, now_us: int, sample: StateSample) -> None:
        """Derive events from a new sample (once per sample, whichever call comes first)."""
        if sample is self._observed:
            return
        self._observed = sample
        gap_us = None if self._last_sample_us is None else now_us - self._last_sample_us
        self._last_sample_us = now_us
        self.last_sample = sample
        if self.mode is Mode.LINK_LOST:
            self._apply(self._link_back_event(sample, gap_us), now_us, "link back")
        event = self._state_event(now_us, sample)
        if event is not None:
            self._apply(event, now_us, event.value)
        self._check_finished()

    def _link_back_event(self, sample: StateSample, gap_us: int | None) -> Event:
        if self._interrupted is Mode.ARMED:
            return Event.LINK_BACK  # still arming: carry on
        if sample.failsafe is not None:
            died = sample.failsafe or not sample.armed
        else:  # ascii: no status bits; a silence as long as the drone's timeout tripped it
            died = gap_us is None or gap_us >= self.config.failsafe_timeout_s * 1e6
        return Event.LINK_BACK_FAILSAFE if died else Event.LINK_BACK

    def _state_event(self, now_us: int, sample: StateSample) -> Event | None:
        c, mode = self.config, self.mode
        first, self._first_sample = self._first_sample, False
        if mode is Mode.DISARMED:
            return Event.FOUND_FLYING if first and self._found_flying(sample) else None
        if mode is Mode.ARMED:
            waited_s = (now_us - self._mode_since_us) / 1e6
            if sample.armed is None:
                return Event.ARM_CONFIRMED if waited_s >= c.ascii_arm_s else None
            if sample.armed and not sample.failsafe:
                return Event.ARM_CONFIRMED
            return Event.ARM_TIMEOUT if waited_s > c.arm_timeout_s else None
        if mode not in AIRBORNE:
            return None
        if sample.failsafe or sample.armed is False:
            return Event.FAILSAFE
        if mode is Mode.FLYING and self._taking_off and self.shaper.climbing_done:
            return Event.TAKEOFF_DONE
        if mode is Mode.LANDING:
            return Event.LANDED if self._on_ground(now_us, sample) else None
        if mode is Mode.TRACK and now_us - self._track_t0_us >= self.track.duration_s() * 1e6:
            return Event.TRACK_DONE
        return None

    def _found_flying(self, sample: StateSample) -> bool:
        """The drone is armed, not in failsafe and at least the lowest hover height up (a
        format without status bits cannot tell, and a drone armed on the ground is not
        flying: it is disarmed as before)."""
        height_m = self.config.ground_z_m - sample.z_m
        return bool(sample.armed and sample.failsafe is False
                    and height_m >= self.config.min_alt_m)

    def _on_ground(self, now_us: int, sample: StateSample) -> bool:
        # Landed = stopped while the landing reference, which keeps descending to below the
        # ground, has run on ahead: the vehicle is standing on something.  Not "height below
        # x": a barometric height can be 0.2 m off either way, and cutting the motors 0.2 m up
        # is a drop.
        c = self.config
        held_back = float(self.shaper.pos_ned_m[2]) - sample.z_m >= c.landed_gap_m
        low = held_back and abs(sample.w_m_s) <= c.landed_speed_m_s
        if not low:
            self._landed_since_us = None
            return False
        if self._landed_since_us is None:
            self._landed_since_us = now_us
        return now_us - self._landed_since_us >= c.landed_hold_s * 1e6

    def _apply(self, what: Action | Event, now_us: int, cause: str):
        target = transition(self.mode, what)
        if target is None or isinstance(target, Refusal):
            return target
        if target == RESUME:
            target = RESUME_MODE.get(self._interrupted, Mode.HOVER)
            if self.quit_requested and target in AIRBORNE:
                target = Mode.LANDING
        entered = self._enter(target, what, now_us, cause)
        if what is Event.ARM_TIMEOUT:
            self.last_message = (f"the drone did not report armed within "
                                 f"{self.config.arm_timeout_s:g} s")
        elif what is Event.FOUND_FLYING:
            self.last_message = "found the drone flying: holding it where it is"
        if entered and self.on_mode is not None:
            self.on_mode(now_us, target, cause, self.last_message)
        return target

    def _enter(self, new: Mode, what, now_us: int, cause: str) -> bool:
        """Enter ``new`` (or re-enter it, for a key that restarts it); True if the mode
        changed."""
        old = self.mode
        if new is Mode.LINK_LOST:
            self._interrupted = old
        elif new is Mode.FLYING and old is Mode.ARMED:
            self._start_takeoff(now_us)
        elif new is Mode.HOVER and (old is not Mode.HOVER or what is Action.HOVER):
            self._taking_off = False
            if what is Event.FOUND_FLYING:
                s = self.last_sample
                self.shaper.take_over([s.x_m or 0.0, s.y_m or 0.0, s.z_m], s.yaw_rad, now_us)
            elif old is Mode.TRACK:
                self.shaper.hold_at(self._track_point(now_us).pos_ned_m)
            else:
                self.shaper.hold()
        elif new is Mode.LANDING and old is not Mode.LANDING:
            if old is Mode.TRACK:
                self.shaper.hold_at(self._track_point(now_us).pos_ned_m)
            self._taking_off = False
            self._landed_since_us = None
            self.shaper.land()
        elif new is Mode.TRACK:
            self._track_t0_us = now_us
            self._track_origin = self.shaper.pos_ned_m.copy()
        if new is old:
            return False
        self._mode_since_us = now_us
        self.mode = new
        self.timeline.append((now_us, new, cause))
        self.last_message = _ENTRY_MESSAGE[new]
        return True

    def _start_takeoff(self, now_us: int) -> None:
        s = self.last_sample
        pos = [0.0, 0.0, self.config.ground_z_m]
        yaw = 0.0
        if s is not None:
            pos = [s.x_m or 0.0, s.y_m or 0.0, s.z_m]
            yaw = s.yaw_rad
        self.shaper.start(pos, yaw, now_us)
        self._taking_off = True

    def _key_effect(self, action: Action) -> None:
        c, sh = self.config, self.shaper
        if action in _VELOCITY_STEP:
            du, dv = _VELOCITY_STEP[action]
            sh.step_velocity(du * c.speed_step_m_s, dv * c.speed_step_m_s)
            self._taking_off = False  # the pilot took over: no automatic hover at the top
        elif action in (Action.UP, Action.DOWN):
            sh.step_altitude(c.alt_step_m if action is Action.UP else -c.alt_step_m)
        elif action in (Action.YAW_RIGHT, Action.YAW_LEFT):
            sign = 1.0 if action is Action.YAW_RIGHT else -1.0
            sh.step_yaw(sign * math.radians(c.yaw_step_deg))

    def _track_point(self, now_us: int) -> FlatPoint:
        track = self.track
        p = track.sample((now_us - self._track_t0_us) / 1e6)
        if not track.relative:
            return p  # a track of places (following a car): flown as it is, with its heading
        offset = self._track_origin - np.asarray(track.sample(0.0).pos_ned_m, float)
        return FlatPoint(np.asarray(p.pos_ned_m, float) + offset, p.vel_ned_m_s,
                         p.acc_ned_m_s2, self.shaper.yaw_rad)

    def _check_finished(self) -> None:
        if self.quit_requested and self.mode in SETTLED:
            self.finished = True

    def _step_message(self) -> str:
        sh = self.shaper
        return (f"{self.mode.value}: u {sh.u_m_s:+.2f} m/s, v {sh.v_m_s:+.2f} m/s, "
                f"alt {self.config.ground_z_m - sh.z_target_m:.2f} m, "
                f"yaw {math.degrees(sh.yaw_target_rad):.0f} deg")

    def _refuse(self, key: str, reason: str) -> KeyResult:
        self.last_refusal = self.last_message = reason
        return self._result(key, "refused", reason)

    def _result(self, key: str, status: str, message: str) -> KeyResult:
        return KeyResult(key=key, status=status, message=message, mode=self.mode)


_VELOCITY_STEP = {Action.FORWARD: (1.0, 0.0), Action.BACK: (-1.0, 0.0),
                  Action.LEFT: (0.0, -1.0), Action.RIGHT: (0.0, 1.0)}
