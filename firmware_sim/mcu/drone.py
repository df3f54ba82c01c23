"""The drone's Arduino: the loop of the KTH thesis (§12.1, Figure 20) on the emulated radio.

Each MCU period: read the state source, encode packets L and Q, ``write(L)``, ``write(Q)``
(``RF24::write()`` blocks as the emulated chip says, so a bad link slows the loop exactly as on
the hardware), and after each write drain the RX FIFO of ACK payloads and drive the ESCs with the
newest valid PWM.
The thesis' drone "will continue to sample the next state" whether or not an answer came back,
and so does this one, in failsafe too.

Why the failsafe is a timer and not a check in the loop
-------------------------------------------------------
On a dead link every ``write()`` retries 15 times and blocks about 30 ms (31 ms at 1 Mbps,
40 ms at 250 kbps), so one loop iteration takes ~60 ms instead of 10.  A deadline checked once
per iteration would cut the motors up to ~60 ms late, and the guarantee "motors off by
``t_cut + timeout + one loop period``" would fail.  So the deadline is a watchdog: a timer
interrupt (on the Arduino, a Timer1 compare match) set to ``last_valid + timeout`` and pushed back
at every valid PWM; it fires at the deadline and writes the motors-off pulses even while the main
loop is stuck inside ``write()``.  ESC pulses are timer-generated on the AVR anyway, so writing
them from an interrupt is what the hardware does.  The timer here is *lazy*: it keeps one pending
event and, when it fires early because the deadline moved, re-arms itself at the new deadline.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from firmware_sim.mcu.ack_decoder import AckPayloadDecoder, CounterMemory
from firmware_sim.mcu.failsafe import LinkFailsafe
from firmware_sim.mcu.state_source import StateSource
from firmware_sim.radio import Nrf24Chip
from firmware_sim.scheduler import Handle, Scheduler
from protocol.errors import ConfigError
from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample, encode_state, sample_from_values
from protocol.wire_format import WireFormat

DRONE_TO_GROUND = b"QGND1"
LOOP_PRIORITY = 10
WATCHDOG_PRIORITY = -5        # an interrupt: ahead of loop code at the same microsecond


@dataclass(frozen=True)
class DroneConfig:
    """How the drone firmware is built.

    Attributes
    ----------
    period_us : int
        MCU loop period (the preset's ``rates.mcu_period_us``; 10 000 µs for kth).
    fmt : WireFormat or str
        State and PWM format, ``"binary"`` or ``"ascii"`` (kept as a WireFormat).
    failsafe_timeout_us : int
        No valid PWM for this long → motors off, FAILSAFE (latched).
    armed : bool
        Start armed (scenarios that start in the air) or disarmed (on the ground).
    vbat_v : float
        Battery voltage reported in Q when the drone has no battery sense (the preset's
        nominal voltage).
    compute_us : int
        MCU time per cycle before the first ``write()``: sensor reads over I2C, filtering and
        packet encoding on a 16 MHz AVR.  An estimate (~0.6 ms for three BNO055 reads at
        400 kHz, the rest for float maths); the loop samples at the start of it.
    auth_key : bytes, optional
        32-byte key: accept only authenticated PWM payloads.
    address : bytes
        The ground MCU's address (PROTOCOL.md §1).
    """

    period_us: int
    fmt: WireFormat | str = WireFormat.BINARY
    failsafe_timeout_us: int = 500_000
    armed: bool = False
    vbat_v: float = 14.8
    compute_us: int = 1_000
    auth_key: bytes | None = None
    address: bytes = DRONE_TO_GROUND

    def __post_init__(self):
        if self.period_us <= 0:
            raise ConfigError(f"MCU period must be positive, got {self.period_us} µs",
                              source="drone", key="period_us")
        object.__setattr__(self, "fmt", WireFormat.parse(
            self.fmt, error=ConfigError, what="format", source="drone", key="fmt"))
        if self.compute_us < 0:
            raise ConfigError("compute time cannot be negative", source="drone",
                              key="compute_us")


class DroneMcu:
    """The drone firmware as a scheduler process, started at construction.

    Parameters
    ----------
    scheduler : Scheduler
    chip : Nrf24Chip
        The drone's radio (PTX: it never listens).
    source : StateSource
        Where the reported state comes from; it is also asked before arming
        (``ready_to_arm``) and told when the arming state changes (``on_arming``), so an
        estimator can freeze its origin without the MCU knowing how.
    esc_output : callable
        ``esc_output(pwm_us)`` with four pulses, µs: the ESCs (the plant's ``apply_pwm``).
    config : DroneConfig
    motors_off_pwm_us : sequence of 4 int
        The preset's "no thrust" pulses (1000 µs for rotor presets).
    battery_sense : callable, optional
        ``battery_sense()`` returns the pack voltage now, V (the divider on an analog pin);
        without it Q carries ``config.vbat_v``.
    counter_memory : CounterMemory, optional
        With ``config.auth_key``: the EEPROM that keeps the last accepted PWM counter across
        reboots (see :class:`~firmware_sim.mcu.ack_decoder.AckPayloadDecoder`).
    """

    def __init__(self, scheduler: Scheduler, chip: Nrf24Chip, source: StateSource,
                 esc_output: Callable[[Sequence[int]], object], config: DroneConfig,
                 motors_off_pwm_us: Sequence[int] = (1000, 1000, 1000, 1000),
                 battery_sense: Callable[[], float] | None = None,
                 counter_memory: CounterMemory | None = None):
        self.config = config
        self.battery_sense = battery_sense
        self.chip = chip
        self.source = source
        self.esc_output = esc_output
        self.motors_off_pwm_us = tuple(int(p) for p in motors_off_pwm_us)
        self._sched = scheduler
        now = scheduler.now_us()
        self.failsafe = LinkFailsafe(config.failsafe_timeout_us, fmt=config.fmt,
                                     armed=config.armed, now_us=now)
        self.decoder = AckPayloadDecoder(config.fmt, config.auth_key, counter_memory)
        self.seq = 0
        self.cycles = 0
        self.overruns = 0
        self.pwm_age_cycles: Counter[int] = Counter()
        self.motors_off_at_us: list[int] = []
        self.esc_pwm_us: tuple[int, ...] | None = None
        self._watchdog: Handle | None = None
        if not config.armed:
            self._output(self.motors_off_pwm_us)
        self._arm_watchdog()
        chip.open_writing_pipe(config.address)
        # the loop touches the airframe only through the ESCs, and _output brings it up to
        # now first: the kernel need not advance it at the loop's other events
        self.process = scheduler.spawn(self._loop(), priority=LOOP_PRIORITY, name="drone-mcu",
                                       world=False)

    # -- the loop -------------------------------------------------------------------------
    def _loop(self):
        sched, cfg, chip = self._sched, self.config, self.chip
        while True:
            start_us = sched.now_us()
            l_pkt, q_pkt = encode_state(self._sample(start_us), cfg.fmt)
            if cfg.compute_us:
                yield cfg.compute_us
            for packet in (l_pkt, q_pkt):
                yield from chip.write(packet)
                # at once, not after both writes: on a dying link write(Q) blocks ~30 ms, and a
                # payload that came on L's ACK must count from when it arrived
                self._drain_acks(sched.now_us())
            self.cycles += 1
            self.seq = (self.seq + 1) & 0xFF
            wait_us = start_us + cfg.period_us - sched.now_us()
            if wait_us > 0:
                yield wait_us
            else:
                self.overruns += 1               # start the next cycle at once, no catch-up

    def _sample(self, now_us: int) -> StateSample:
        r = self.source.read(now_us)
        fs = self.failsafe
        # every cycle: the fields in StateSample's order, without the keyword __init__
        return sample_from_values((
            self.seq, (now_us // 1000) & 0xFFFF, r.roll_rad, r.pitch_rad, r.yaw_rad, r.p_rad_s,
            r.q_rad_s, r.r_rad_s, r.u_m_s, r.v_m_s, r.w_m_s, r.x_m, r.y_m, r.z_m,
            self.config.vbat_v if self.battery_sense is None else self.battery_sense(),
            fs.armed, fs.failsafe, r.gnss_fix, r.estimator_ok))

    def _drain_acks(self, now_us: int) -> None:
        chip = self.chip
        while chip.available():
            cmd = self.decoder.decode(chip.read())
            if cmd is not None:
                self._apply(cmd, now_us)

    def _apply(self, cmd: PwmCommand, now_us: int) -> None:
        if cmd.seq is not None:
            self.pwm_age_cycles[(self.seq - cmd.seq) & 0xFF] += 1
        fs = self.failsafe
        was_armed = fs.armed
        # the pre-arm check only matters when an arm could happen (and costs nothing otherwise)
        allowed = fs.motors_enabled or self.source.ready_to_arm(now_us)
        enabled = fs.accept(cmd, now_us, arm_allowed=allowed)
        self._output(cmd.pwm_us if enabled else self.motors_off_pwm_us)
        self._arm_watchdog()
        if fs.armed != was_armed:
            self.source.on_arming(fs.armed, now_us)

    def _output(self, pwm_us: Sequence[int]) -> None:
        self.esc_pwm_us = tuple(pwm_us)
        self._sched.sync_worlds()            # the pulses act from now: the plant must be here
        self.esc_output(self.esc_pwm_us)

    # -- the watchdog (a timer interrupt) ---------------------------------------------------
    def _arm_watchdog(self) -> None:
        if self._watchdog is None:
            self._watchdog = self._sched.at(self.failsafe.deadline_us, self._on_watchdog,
                                            priority=WATCHDOG_PRIORITY, name="drone-failsafe")

    def _on_watchdog(self, now_us: int) -> None:
        self._watchdog = None
        fs = self.failsafe
        if now_us < fs.deadline_us:
            self._arm_watchdog()                 # kicked meanwhile: wait for the new deadline
            return
        if fs.expire(now_us):
            self._output(self.motors_off_pwm_us)
            self.motors_off_at_us.append(now_us)
            self.source.on_arming(False, now_us)

    # -- reporting ------------------------------------------------------------------------
    def stats(self) -> dict:
        """Counters and events; times in simulated seconds."""
        rec = self.failsafe.record
        return {
            "cycles": self.cycles,
            "loop_overruns": self.overruns,
            "armed": self.failsafe.armed,
            "failsafe": self.failsafe.failsafe,
            "failsafe_events": rec.failsafe_events,
            "failsafe_at_s": [t / 1e6 for t in rec.failsafe_at_us],
            "motors_off_at_s": [t / 1e6 for t in self.motors_off_at_us],
            "armed_at_s": [t / 1e6 for t in rec.armed_at_us],
            "arm_refused": rec.arm_refused,
            "commands": dict(rec.commands),
            "pwm_valid": self.decoder.valid,
            "pwm_rejected": dict(self.decoder.rejected),
            "pwm_age_cycles": {str(k): v for k, v in sorted(self.pwm_age_cycles.items())},
            "esc_pwm_us": list(self.esc_pwm_us) if self.esc_pwm_us is not None else None,
        }
