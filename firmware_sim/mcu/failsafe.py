"""Arming and the link failsafe of the drone (PROTOCOL.md §3), as a pure state machine.

No clock and no scheduler here: every method takes ``now_us``.  The drone wires it to a timer
(:mod:`firmware_sim.mcu.drone`) that calls :meth:`LinkFailsafe.expire` at :attr:`deadline_us`.

Rules:

* every *valid* PWM payload moves the deadline to ``now + timeout`` (invalid ones do not);
* armed and past the deadline → FAILSAFE: motors off, disarmed, latched.  A disarmed drone has
  its motors off already, so an idle drone on the ground never "fails safe";
* a format with a command byte (binary, and the authenticated payloads of a binary link):
  command ``arm`` arms (and clears a latched failsafe), ``disarm`` and ``kill``
  disarm (a failsafe stays latched through them);
* a pre-arm check (``arm_allowed=False``, e.g. no GNSS fix yet) refuses an arm, counted in
  ``record.arm_refused``; the ground station keeps asking until the drone reports armed;
* without a command byte (ascii) the drone arms, at power-up and out of a failsafe alike, on a
  *rise* (any pulse above 1000 µs) that follows at least 1 s of valid all-000 payloads without a
  gap (a failsafe deadline passing counts as a gap).  A rise after a shorter zero spell restarts
  the count; the thesis' ESCs arm the same way, on a low throttle held before the first pulse.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from protocol.errors import ConfigError
from protocol.pwm import PWM_MIN_US, PwmCommand
from protocol.wire_format import WireFormat

#: ascii: how long all-000 must be held before a rise arms the drone
ASCII_ARM_HOLD_US = 1_000_000


@dataclass
class FailsafeRecord:
    """What happened, for the run's JSON (times in simulated µs)."""

    failsafe_at_us: list[int] = field(default_factory=list)
    armed_at_us: list[int] = field(default_factory=list)
    disarmed_at_us: list[int] = field(default_factory=list)
    arm_refused: int = 0
    commands: dict[str, int] = field(default_factory=lambda: dict.fromkeys(
        ("arm", "disarm", "kill"), 0))

    @property
    def failsafe_events(self) -> int:
        return len(self.failsafe_at_us)


class LinkFailsafe:
    """Arming state plus the "no valid PWM for ``timeout_us``" failsafe.

    Parameters
    ----------
    timeout_us : int
        ``failsafe_timeout_s`` in µs (0.5 s by default in the vehicle).
    fmt : WireFormat or str
        The link's format (a binary link's authenticated payloads included): whether its PWM
        has a command byte decides the arming rule.
    armed : bool
        Start armed (a scenario that starts in the air) or disarmed (on the ground).
    now_us : int
        Power-up time; the first deadline is ``now_us + timeout_us``.
    """

    def __init__(self, timeout_us: int, *, fmt: WireFormat | str = WireFormat.BINARY,
                 armed: bool = False, now_us: int = 0):
        if timeout_us <= 0:
            raise ConfigError(f"failsafe timeout must be positive, got {timeout_us} µs",
                              source="failsafe", key="failsafe_timeout_s")
        self.fmt = WireFormat.parse(fmt, error=ConfigError, what="format", source="failsafe",
                                    key="fmt")
        self._arming = self._command_arming if self.fmt.carries_command else self._rise_arming
        self.timeout_us = int(timeout_us)
        self.armed = bool(armed)
        self.failsafe = False
        self.last_valid_us = int(now_us)
        self._zero_since_us: int | None = None
        self._arm_allowed = True
        self.record = FailsafeRecord()
        if self.armed:
            self.record.armed_at_us.append(int(now_us))

    @property
    def deadline_us(self) -> int:
        """When the failsafe trips unless a valid PWM payload arrives first."""
        return self.last_valid_us + self.timeout_us

    @property
    def motors_enabled(self) -> bool:
        return self.armed and not self.failsafe

    def accept(self, cmd: PwmCommand, now_us: int, *, arm_allowed: bool = True) -> bool:
        """Take one valid PWM payload; return True when its pulses may drive the motors.

        ``arm_allowed`` False is a failed pre-arm check: an arm request is refused.
        """
        if now_us > self.deadline_us:
            self._zero_since_us = None     # the deadline passed unseen: a gap in any zero spell
        self.last_valid_us = int(now_us)
        self._arm_allowed = arm_allowed
        self._arming(cmd, now_us)
        return self.motors_enabled

    def expire(self, now_us: int) -> bool:
        """The deadline timer fired: trip when armed and overdue; True when it tripped now."""
        if now_us < self.deadline_us:
            return False
        self._zero_since_us = None
        if not self.motors_enabled:
            return False
        self.failsafe = True
        self.armed = False
        self.record.failsafe_at_us.append(int(now_us))
        return True

    def _command_arming(self, cmd: PwmCommand, now_us: int) -> None:
        if cmd.command != "none":
            self._command(cmd.command, now_us)

    def _command(self, command: str, now_us: int) -> None:
        self.record.commands[command] += 1
        if command == "arm":
            if not self.motors_enabled and not self._arm_allowed:
                self.record.arm_refused += 1
                return
            if not self.motors_enabled:
                self.record.armed_at_us.append(int(now_us))
            self.armed, self.failsafe = True, False
        elif self.armed:                       # disarm, kill
            self.armed = False
            self.record.disarmed_at_us.append(int(now_us))

    def _rise_arming(self, cmd: PwmCommand, now_us: int) -> None:
        if self.motors_enabled:
            return
        if all(p <= PWM_MIN_US for p in cmd.pwm_us):
            if self._zero_since_us is None:
                self._zero_since_us = int(now_us)
            return
        held = self._zero_since_us is not None and now_us - self._zero_since_us >= \
            ASCII_ARM_HOLD_US
        self._zero_since_us = None
        if held:
            self._command("arm", now_us)
