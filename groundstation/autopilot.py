"""The laptop's side of a control cycle, on bytes: L/Q packets in, an ACK-payload PWM out.

Transport-agnostic: the ideal link calls :meth:`Autopilot.on_state_packets` directly; the serial
link calls it for every 'S' frame it deframes.  What to fly comes from a trajectory (headless
scenarios) or, in the TUI, from the pilot's mode machine.
"""

from __future__ import annotations

from protocol.errors import DecodeError
from protocol.pwm import encode_pwm
from protocol.state_packets import StateSample, decode_state

from .control.loop import ControlLoop, state_from_sample


class Autopilot:
    """Decodes state, runs the control loop, encodes the answer.

    Parameters
    ----------
    loop : ControlLoop
    fmt : str
        Wire format of both directions, ``"binary"`` or ``"ascii"``.
    """

    def __init__(self, loop: ControlLoop, *, fmt: str = "binary"):
        self.loop = loop
        self.fmt = fmt
        self.last_sample: StateSample | None = None
        self.decode_errors = 0
        self._last_xy = (0.0, 0.0)

    def on_state_packets(self, l_pkt: bytes, q_pkt: bytes, now_us: int) -> bytes | None:
        """Answer one cycle's state; None (and a counted error) if it does not decode."""
        try:
            sample = decode_state(l_pkt, q_pkt, self.fmt)
        except DecodeError:
            self.decode_errors += 1
            return None
        self.last_sample = sample
        x = state_from_sample(sample, last_xy=self._last_xy)
        self._last_xy = (x[9], x[10])
        cmd = self.loop.step(x, now_us, seq=sample.seq)
        return encode_pwm(cmd, self.fmt)
