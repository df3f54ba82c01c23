"""The assembled Arduino vehicle: determinism, its stats, serial-bound loop rates, a noisy line."""

import pytest

from firmware_sim.scheduler import Scheduler
from firmware_sim.serial_line import frame_time_us
from firmware_sim.vehicle import ArduinoVehicle
from protocol.errors import ConfigError
from protocol.serial_frame import SerialFramer
from protocol.serial_messages import Heartbeat, LinkTelemetry

from .laptop import FakeLaptop
from .mcu.conftest import KTH, build, hover_pwm

BAUD = 115_200


def _fly(seconds=2.0, **kwargs):
    sched, v = build(airborne=True, **kwargs)
    lap = FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), fmt=kwargs.get("fmt", "binary"))
    sched.run_until(round(seconds * 1e6))
    return v, lap


def test_same_seed_same_run_and_another_seed_another():
    a, _ = _fly(loss="ge:p_good=0.05,p_bad=0.9,good_ms=100,bad_ms=30", seed=11,
                serial_byte_error_rate=0.005)
    b, _ = _fly(loss="ge:p_good=0.05,p_bad=0.9,good_ms=100,bad_ms=30", seed=11,
                serial_byte_error_rate=0.005)
    c, _ = _fly(loss="ge:p_good=0.05,p_bad=0.9,good_ms=100,bad_ms=30", seed=12,
                serial_byte_error_rate=0.005)
    assert a.stats() == b.stats()
    assert (a.plant.state12 == b.plant.state12).all()
    assert a.stats() != c.stats()


def test_stats_carry_what_the_run_json_needs():
    v, _ = _fly(0.5)
    st = v.stats()
    for key in ("sent", "acked", "lost", "retransmits", "crc_errors", "duplicates"):
        assert isinstance(st["radio"][key], int)
    assert {"bytes", "corrupted"} <= set(st["serial"])
    assert {"resyncs", "payloads_queued", "payloads_replaced"} <= set(st["ground_mcu"])
    assert {"failsafe_events", "failsafe_at_s", "motors_off_at_s", "pwm_valid",
            "pwm_rejected"} <= set(st["drone"])
    assert st["radio"]["sent"] == 2 * st["drone"]["cycles"]


def test_starting_on_the_ground_is_disarmed_and_at_rest():
    sched = Scheduler()
    v = ArduinoVehicle(sched, KTH)
    sched.run_until(1_000_000)
    assert v.plant.on_ground and not v.drone.failsafe.armed
    assert v.drone.esc_pwm_us == (1000,) * 4


def test_bad_configuration_is_a_config_error():
    for kwargs in ({"fmt": "hex"}, {"data_rate": "3M"}, {"loss": "bogus"},
                   {"failsafe_timeout_s": 0.0}, {"baud": 0}):
        with pytest.raises(ConfigError):
            ArduinoVehicle(Scheduler(), KTH, **kwargs)


def _frame_len(frame_type, payload_len):
    return len(SerialFramer().encode(frame_type, bytes(payload_len)))


def serial_bound_hz(fmt: str, baud: int = BAUD) -> float:
    """Closed form: the line's byte rate less 1 Hz 'T' + 'H', over one 'S' frame per cycle."""
    s_len = _frame_len(0x53, 39 if fmt == "binary" else 53)
    per_second = _frame_len(0x54, 28) + len(SerialFramer().encode(
        0x48, Heartbeat("ground_mcu").encode()))
    return (baud / 10 - per_second) / s_len


def test_closed_form_serial_bound():
    assert _frame_len(0x53, 39) == 44 and _frame_len(0x53, 53) == 58
    assert frame_time_us(44, BAUD) == pytest.approx(3819.4, abs=0.05)
    assert len(SerialFramer().encode(0x54, LinkTelemetry(0).encode())) == 33
    assert serial_bound_hz("binary") == pytest.approx(260.9, abs=0.05)
    assert serial_bound_hz("ascii") == pytest.approx(197.9, abs=0.05)


@pytest.mark.parametrize("fmt, ok_hz, over_hz", [("binary", 260, 300), ("ascii", 195, 230)])
def test_the_serial_line_sustains_its_bound_and_throttles_the_loop_above_it(fmt, ok_hz,
                                                                            over_hz):
    v, lap = _fly(3.0, fmt=fmt, mcu_hz=ok_hz)
    assert v.drone.overruns == 0 and v.stats()["radio"]["rx_fifo_overflows"] == 0
    assert len(lap.states) >= 3 * ok_hz - 2                  # every cycle reached the laptop

    v, lap = _fly(3.0, fmt=fmt, mcu_hz=over_hz)
    delivered_hz = len(lap.states) / 3.0
    assert delivered_hz == pytest.approx(serial_bound_hz(fmt), rel=0.01)
    # the ground MCU blocks in Serial.write, its RX FIFO fills, the drone's writes retry
    assert v.stats()["radio"]["rx_fifo_overflows"] > 50
    assert v.drone.cycles / 3.0 < serial_bound_hz(fmt) + 2
    assert len(lap.telemetry) == 3                           # 'T' is not starved


def test_one_percent_garbled_serial_bytes_cost_frames_not_the_flight():
    v, lap = _fly(10.0, serial_byte_error_rate=0.01, seed=4)
    st = v.stats()
    assert st["serial"]["corrupted"] > 400
    drops_laptop = sum(n for cause, n in lap.framer.stats.items() if cause != "frames")
    drops_mcu = sum(n for cause, n in st["ground_mcu"]["serial_rx"].items() if cause != "frames")
    assert drops_laptop > 100 and drops_mcu > 20
    # 0.99^44 = 64 % of 'S' frames survive, then 0.99^16 = 85 % of the answers: ~55 %
    assert 0.5 < len(lap.states) / st["drone"]["cycles"] < 0.7
    assert st["drone"]["pwm_valid"] > 0.5 * st["drone"]["cycles"]
    assert st["drone"]["failsafe_events"] == 0
    assert sum(st["drone"]["pwm_rejected"].values()) == 0   # the CRC caught every garbled 'P'
