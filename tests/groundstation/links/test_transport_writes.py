"""Writes to a pty (or device) never wait for a peer that does not read."""

import os
import time
import tty

from groundstation.links.transports import open_serial
from protocol.pwm import PwmCommand, encode_pwm
from protocol.serial_frame import FRAME_PWM, SerialFramer


def test_a_full_pty_takes_what_fits_at_once_and_torn_frames_are_closed():
    master, slave = os.openpty()
    tty.setraw(slave)
    transport = open_serial(os.ttyname(slave))
    framer = SerialFramer()
    payload = encode_pwm(PwmCommand(7, (1500, 1510, 1490, 1505)))
    wire = framer.encode(FRAME_PWM, payload)
    t0 = time.perf_counter()
    taken = [transport.write(wire) for _ in range(3000)]
    elapsed_s = time.perf_counter() - t0
    # nobody reads the master: the buffer fills within the first hundred frames; every later
    # write returns at once (pyserial's own write would spin for its timeout each time)
    assert elapsed_s < 1.0
    assert transport.short_writes > 100 and taken[-1] < len(wire)
    os.set_blocking(master, False)
    received = bytearray()
    while True:
        try:
            chunk = os.read(master, 65536)
        except BlockingIOError:
            break
        if not chunk:
            break
        received += chunk
    transport.write(wire)  # room again: a frame cut short before is closed by a delimiter
    received += os.read(master, 65536)
    rx = SerialFramer()
    rx.feed(bytes(received))
    frames = []
    while (frame := rx.next_frame()) is not None:
        frames.append(frame)
    # every whole frame arrives intact; at most the one cut short is lost, as a counted drop
    assert all(f.type == FRAME_PWM and f.payload == payload for f in frames)
    assert len(frames) >= taken.count(len(wire))
    drops = sum(n for cause, n in rx.stats.items() if cause != "frames")
    assert drops <= 1
    transport.close()
    os.close(master)
