"""The ground MCU's receive state machine (KTH thesis §12.1, Figure 22), pure.

Stage 0 waits for a packet keyed 'L', stage 1 for the 'Q' of the same cycle, stage 2 sends both
over serial as one 'S' frame ("SoS") and the machine is back in stage 0.  A key mismatch (in
either stage) returns to stage 0 and counts one *resync*.

The packet that caused a mismatch is not thrown away blindly: it is looked at again as stage 0
would.  The usual mismatch is an 'L' arriving while stage 1 waits for a 'Q' (that cycle's Q was
lost on the air); that L is the start of the next pair, and discarding it, as a literal reading of
Figure 22 would, costs the next cycle too (its Q would then mismatch in stage 0).  Anything else
(a 'Q' in stage 0, an unknown key) is dropped.

In a format with a seq (binary: byte 1) the pair must also carry the same seq: a Q whose seq
differs from the waiting L's belongs to another cycle and is a mismatch too, so the laptop is
never sent a pair its decoder would reject.  The ascii format has no seq, so only the keys are
checked.
The ground MCU forwards the packets byte for byte; it does not decode them.
"""

from __future__ import annotations

from protocol.errors import ConfigError
from protocol.state_packets import KEY_L, KEY_Q
from protocol.wire_format import WireFormat

WAIT_L, WAIT_Q = 0, 1


class StageMachine:
    """Pairs packets L and Q of one cycle.

    Parameters
    ----------
    fmt : WireFormat or str
        The link's format: keys and seq checked when it carries a seq (binary), keys only
        otherwise (ascii).

    Attributes
    ----------
    stage : int
        0 (waiting for L) or 1 (waiting for Q); stage 2 is transient inside :meth:`feed`.
    resyncs : int
        Mismatches that sent the machine back to stage 0.
    pairs : int
        Complete L + Q pairs produced.
    dropped : int
        Packets that never became part of a pair (an L whose Q never came, a stray Q, an
        unknown key).
    """

    def __init__(self, fmt: WireFormat | str = WireFormat.BINARY):
        self._check_seq = WireFormat.parse(fmt, error=ConfigError, what="format",
                                           source="ground MCU", key="fmt").carries_seq
        self.stage = WAIT_L
        self._l: bytes | None = None
        self.resyncs = 0
        self.pairs = 0
        self.dropped = 0

    def feed(self, packet: bytes) -> tuple[bytes, bytes] | None:
        """Take one received packet; return ``(L, Q)`` when it completes a pair."""
        key = packet[:1]
        if self.stage == WAIT_Q:
            if key == KEY_Q and self._same_cycle(self._l, packet):
                pair = (self._l, bytes(packet))
                self.stage, self._l = WAIT_L, None
                self.pairs += 1
                return pair                       # stage 2: send over serial
            self.resyncs += 1                     # mismatch → stage 0, then look again
            self.dropped += 1                     # the waiting L
            self.stage, self._l = WAIT_L, None
            if key != KEY_L:
                self.dropped += 1
                return None
        elif key != KEY_L:
            self.resyncs += 1
            self.dropped += 1
            return None
        self.stage, self._l = WAIT_Q, bytes(packet)
        return None

    def _same_cycle(self, packet_l: bytes, packet_q: bytes) -> bool:
        if not self._check_seq:
            return True
        return len(packet_l) > 1 and len(packet_q) > 1 and packet_l[1] == packet_q[1]
