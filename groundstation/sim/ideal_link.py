"""The ideal link: state and PWM bytes cross between drone and ground station at once, lossless.

Even here only bytes cross: the drone side encodes its state with the wire codec, the ground
station decodes it, and the PWM answer comes back as an encoded ACK payload.  What is ideal is the
channel (no delay, no loss, no serial hop), so controller problems show up apart from link ones.
"""

from __future__ import annotations

from collections.abc import Callable

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler
from protocol.pwm import decode_pwm
from protocol.state_packets import StateSample, encode_state

#: The ground station's side of the ideal link: (l, q, now_us) -> PWM payload bytes or None.
GroundHandler = Callable[[bytes, bytes, int], bytes | None]


def sample_from_truth(plant: Plant, seq: int, t_us: int) -> StateSample:
    """The drone's report when its state source is the plant itself (no sensors).

    Honestly named: this is what a perfect estimator would report, quantised only by the wire.
    """
    x = plant.x[:12].tolist()  # Python floats: cheaper to round and pack than numpy scalars
    return StateSample(seq=seq & 0xFF, t_ms=(t_us // 1000) & 0xFFFF, roll_rad=x[0],
                       pitch_rad=x[1], yaw_rad=x[2], p_rad_s=x[3], q_rad_s=x[4], r_rad_s=x[5],
                       u_m_s=x[6], v_m_s=x[7], w_m_s=x[8], x_m=x[9], y_m=x[10], z_m=x[11],
                       vbat_v=plant.params.battery_v, armed=True, failsafe=False, gnss_fix=True,
                       estimator_ok=True)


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
