"""The ideal link: state and PWM bytes cross between drone and ground station at once, lossless.

Even here only bytes cross: the drone side encodes its state with the wire codec, the ground
station decodes it, and the PWM answer comes back as an encoded ACK payload.  What is ideal is the
channel (no delay, no loss, no serial hop), so controller problems show up apart from link ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler
from protocol.pwm import decode_pwm
from protocol.serial_frame import FRAME_PWM, FRAME_STATE, SerialFramer
from protocol.state_packets import StateSample, encode_state, sample_from_values

#: The ground station's side of the ideal link: (l, q, now_us) -> PWM payload bytes or None.
GroundHandler = Callable[[bytes, bytes, int], bytes | None]


def sample_from_truth(plant: Plant, seq: int, t_us: int) -> StateSample:
    """The drone's report when its state source is the plant itself (no sensors).

    Honestly named: this is what a perfect estimator would report, quantised only by the wire.
    """
    x = plant.x[:12].tolist()  # Python floats: cheaper to round and pack than numpy scalars
    return sample_from_values((seq & 0xFF, (t_us // 1000) & 0xFFFF, *x,
                               plant.params.battery_v, True, False, True, True))


class IdealLinkVehicle:
    """Samples the plant every MCU cycle, sends L/Q bytes, applies the PWM bytes it gets back.

    Parameters
    ----------
    scheduler : Scheduler
    plant : Plant
    ground : GroundHandler
    fmt : str
        State/PWM wire format, ``"binary"`` or ``"ascii"``.
    """

    def __init__(self, scheduler: Scheduler, plant: Plant, ground: GroundHandler, *,
                 fmt: str = "binary"):
        self.plant = plant
        self.ground = ground
        self.fmt = fmt
        self.seq = 0
        self.sent = self.acked = 0
        self.last_pwm_us: tuple[int, ...] = tuple(plant.actuation.motors_off_pwm())
        scheduler.every(plant.params.rates.mcu_period_us, self._cycle, priority=10,
                        name="ideal-link-cycle")

    def _cycle(self, now_us: int) -> None:
        l_pkt, q_pkt = encode_state(sample_from_truth(self.plant, self.seq, now_us), self.fmt)
        self.sent += 2
        payload = self.ground(l_pkt, q_pkt, now_us)
        self.seq += 1
        if payload is None:
            return
        self.acked += 2
        cmd = decode_pwm(payload, self.fmt)
        self.last_pwm_us = cmd.pwm_us
        self.plant.apply_pwm(cmd.pwm_us)


class _HostEnd:
    """The laptop's end of the ideal serial link: bytes arrive the instant they are sent."""

    def __init__(self, scheduler: Scheduler, on_write: Callable[[bytes], None]):
        self._inbox = bytearray()
        self._on_write = on_write
        self.arrival = scheduler.signal("ideal.host.arrival")

    def deliver(self, data: bytes) -> None:
        self._inbox += data
        self.arrival.fire()

    def read_available(self) -> bytes:
        data, self._inbox = bytes(self._inbox), bytearray()
        return data

    def write(self, data: bytes) -> int:
        self._on_write(bytes(data))
        return len(data)


class IdealSerialVehicle:
    """The ideal link behind a serial-frame interface, for flights that need a SerialLink.

    Each MCU cycle the drone's state goes out as an 'S' frame that lands at once; 'P' frames from
    the laptop are applied the moment they are written.  Arms on 'arm', cuts the motors on
    'disarm'/'kill'; no radio, no serial timing, no failsafe (that is what ``--link nrf24`` is
    for).  Exposes the same ``host``/``plant``/``esc_pwm_us`` as the emulated vehicle.
    """

    def __init__(self, scheduler: Scheduler, plant: Plant, *, fmt: str = "binary",
                 armed: bool = False):
        self.plant = plant
        self.fmt = fmt
        self.armed = armed
        self.seq = 0
        self.esc_pwm_us: tuple[int, ...] | None = None
        self._framer = SerialFramer()
        self.host = _HostEnd(scheduler, self._from_laptop)
        self._off = tuple(plant.actuation.motors_off_pwm().tolist())
        scheduler.every(plant.params.rates.mcu_period_us, self._cycle, priority=10,
                        name="ideal-serial-cycle")

    def _cycle(self, now_us: int) -> None:
        sample = sample_from_truth(self.plant, self.seq, now_us)
        if not self.armed:
            sample = replace(sample, armed=False)
        l_pkt, q_pkt = encode_state(sample, self.fmt)
        self.seq += 1
        self.host.deliver(self._framer.encode(FRAME_STATE, l_pkt + q_pkt))

    def _from_laptop(self, data: bytes) -> None:
        self._framer.feed(data)
        while (frame := self._framer.next_frame()) is not None:
            if frame.type != FRAME_PWM:
                continue
            cmd = decode_pwm(frame.payload, self.fmt)
            if cmd.command == "arm":
                self.armed = True
            elif cmd.command in ("disarm", "kill"):
                self.armed = False
            self.esc_pwm_us = cmd.pwm_us if self.armed else self._off
            self.plant.apply_pwm(self.esc_pwm_us)
