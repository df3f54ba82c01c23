"""The emulated 8N1 USB serial line: timing from the baud rate, buffers, notification, garbling."""

import math

import numpy as np
import pytest

from firmware_sim.scheduler import Scheduler
from firmware_sim.serial_line import SerialLine, byte_time_us, frame_time_us
from protocol.errors import ConfigError
from protocol.serial_frame import SerialFramer
from protocol.serial_messages import encode_state_payload
from protocol.state_packets import StateSample, encode_state


def s_frame() -> bytes:
    s = StateSample(seq=7, t_ms=1234, roll_rad=0.1, pitch_rad=0.0, yaw_rad=1.0, p_rad_s=0.0,
                    q_rad_s=0.0, r_rad_s=0.0, u_m_s=0.0, v_m_s=0.0, w_m_s=0.0, x_m=1.0,
                    y_m=2.0, z_m=-3.0, vbat_v=15.2, armed=True, failsafe=False, gnss_fix=True,
                    estimator_ok=True)
    return SerialFramer().encode(0x53, encode_state_payload(*encode_state(s)))


def arrival_times(sched, endpoint, data_len, horizon_us):
    """Run and record (t_us, total bytes readable) whenever the count changes, 1 µs steps."""
    seen, got = [], 0
    for t in range(0, horizon_us):
        sched.run_until(t)
        got += len(endpoint.read_available())
        if not seen or seen[-1][1] != got:
            seen.append((t, got))
        if got == data_len:
            break
    return seen


def test_a_44_byte_s_frame_takes_3_82_ms_at_115200():
    frame = s_frame()
    assert len(frame) == 44
    assert frame_time_us(44, 115_200) == pytest.approx(3819.4, abs=0.1)
    sched = Scheduler()
    line = SerialLine(sched, 115_200)
    assert line.mcu.write(frame) == 44
    seen = arrival_times(sched, line.host, 44, 5_000)
    assert seen[-1] == (math.ceil(44 * 1e7 / 115_200), 44)        # the stop bit of byte 44
    assert seen[1] == (math.ceil(1e7 / 115_200), 1)               # one byte after 86.8 µs


def test_one_megabaud_is_ten_microseconds_a_byte():
    sched = Scheduler()
    line = SerialLine(sched, 1_000_000)
    line.host.write(b"\x55" * 44)
    assert byte_time_us(1_000_000) == 10.0
    sched.run_until(439)
    assert len(line.mcu.read_available()) == 43
    sched.run_until(440)
    assert line.mcu.read_available() == b"\x55"


def test_bytes_queue_behind_earlier_bytes_and_directions_are_independent():
    sched = Scheduler()
    line = SerialLine(sched, 115_200)
    bt = byte_time_us(115_200)
    line.mcu.write(b"a" * 20)
    sched.run_until(500)
    line.mcu.write(b"b" * 20)            # must wait for the first 20 to go out
    line.host.write(b"c" * 20)           # the other direction is free
    sched.run_until(math.ceil(20 * bt) + 500)
    assert line.mcu.read_available() == b"c" * 20
    sched.run_until(math.ceil(40 * bt) - 1)
    assert line.host.read_available() == b"a" * 20 + b"b" * 19
    sched.run_until(math.ceil(40 * bt))
    assert line.host.read_available() == b"b"


def test_arrival_signal_wakes_a_waiting_process_when_the_chunk_has_landed():
    sched = Scheduler()
    line = SerialLine(sched, 115_200)
    woke, calls = [], []
    line.host.add_listener(lambda: calls.append(sched.now_us()))

    def reader():
        yield line.host.arrival
        woke.append((sched.now_us(), line.host.read_available()))

    sched.spawn(reader())
    sched.run_until(100)
    line.mcu.write(b"hello")
    sched.run_until(10_000)
    t_land = math.ceil(100 + 5 * byte_time_us(115_200))
    assert woke == [(t_land, b"hello")]
    assert calls == [t_land]


def test_the_mcu_transmit_buffer_takes_what_fits_and_says_when_there_is_room():
    sched = Scheduler()
    line = SerialLine(sched, 115_200)
    bt = byte_time_us(115_200)
    taken = line.mcu.write(bytes(200))
    assert taken == 65                   # 64 in the buffer + the one already shifting out
    assert line.mcu.write(b"x") == 0
    wait = line.mcu.us_until_writable()
    assert wait == math.ceil(bt)
    sched.run_until(wait - 1)
    assert line.mcu.write(b"x") == 0
    sched.run_until(wait)
    assert line.mcu.write(b"x") == 1
    assert line.host.write(bytes(3000)) == 3000        # the laptop's buffer is large


def test_mcu_receive_buffer_overflow_loses_the_newest_bytes():
    sched = Scheduler()
    line = SerialLine(sched, 1_000_000)
    line.host.write(bytes(range(100)))
    sched.run_until(2_000)
    assert line.mcu.read_available() == bytes(range(64))
    assert line.stats()["mcu_rx_overflow_bytes"] == 36


def test_garbling_rate_is_binomial_and_counted_per_direction():
    sched = Scheduler()
    n, p = 100_000, 0.01
    line = SerialLine(sched, 1_000_000, byte_error_rate=p, rng=np.random.default_rng(5),
                      mcu_buffer_bytes=n, host_buffer_bytes=n)
    assert line.host.write(bytes(n)) == n
    sched.run_until(n * 10 + 10)
    out = line.mcu.read_available()
    stats = line.stats()
    assert len(out) == n and stats["corrupted_to_host"] == 0
    k = stats["corrupted_to_mcu"]
    assert k == stats["corrupted"] == sum(1 for b in out if b)
    assert abs(k - n * p) < 4 * math.sqrt(n * p * (1 - p))    # binomial, 4 sigma


def test_garbled_bytes_always_differ_and_the_seed_reproduces_them():
    def run(seed):
        sched = Scheduler()
        line = SerialLine(sched, 1_000_000, byte_error_rate=0.05,
                          rng=np.random.default_rng(seed), mcu_buffer_bytes=100_000)
        data = bytes(20_000)
        line.host.write(data)
        sched.run_until(300_000)
        return line.mcu.read_available(), line.stats()["corrupted"]

    out_a, k_a = run(3)
    out_b, k_b = run(3)
    out_c, _ = run(4)
    assert out_a == out_b and k_a == k_b and out_a != out_c
    assert sum(1 for b in out_a if b != 0) == k_a           # every counted byte changed


def test_bad_configuration_is_refused():
    with pytest.raises(ConfigError):
        SerialLine(Scheduler(), 0)
    with pytest.raises(ConfigError):
        SerialLine(Scheduler(), 115_200, byte_error_rate=1.5)
    with pytest.raises(ConfigError):
        SerialLine(Scheduler(), 115_200, byte_error_rate=0.1)         # no generator
