"""The ground MCU bridge: telemetry and heartbeats, one queued payload, resyncs, bad input."""

import numpy as np

from firmware_sim.mcu.ack_slot import AckPayloadSlot
from protocol.serial_frame import FRAME_PWM, SerialFramer
from protocol.serial_messages import Heartbeat

from ..laptop import FakeLaptop
from .conftest import build, hover_pwm


def test_telemetry_and_heartbeat_at_1_hz_with_the_bridge_counters():
    sched, v = build(airborne=True)
    lap = FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), heartbeat=True)
    sched.run_until(5_500_000)
    times = [t for t, _ in lap.telemetry]
    assert len(times) == 6                                     # t = 0, 1, ..., 5 s
    assert all(abs(b - a - 1_000_000) < 5_000 for a, b in zip(times, times[1:], strict=False))
    assert [h for _, h in lap.heartbeats] == [Heartbeat("ground_mcu", 1, "binary")] * 6
    last = lap.telemetry[-1][1]
    assert last.t_ms == 5_000
    assert 990 <= last.rx_packets <= 1_002                     # 2 packets per 10 ms cycle
    assert last.ack_payloads_queued >= 495
    assert last.resyncs == last.duplicates == last.rx_fifo_overflows == 0
    assert v.ground.laptop_heartbeats == 6 and v.ground.stats()["laptop_format"] == "binary"


def test_a_laptop_on_the_other_format_gets_one_error_report():
    sched, v = build()
    lap = FakeLaptop(sched, v.host, arm=False, heartbeat=True, heartbeat_format="ascii")
    sched.run_until(3_500_000)
    assert [(e.code, e.text) for e in lap.errors] == [(1, "laptop ascii, MCU binary")]


def test_resyncs_under_loss_match_between_telemetry_and_the_stage_machine():
    # a packet is missing only when all 16 attempts are lost: 0.9^16 = 19 % at 90 % loss
    sched, v = build(airborne=True, loss="iid:p=0.9", seed=3)
    lap = FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    sched.run_until(4_100_000)
    tele = lap.telemetry[-1][1]
    assert tele.resyncs > 10
    assert v.ground.stages.resyncs >= tele.resyncs
    missing = v.stats()["radio"]["sent"] - v.stats()["radio"]["received"]
    assert tele.resyncs <= missing                            # one lost packet, one resync
    # every 'S' frame the laptop got is a consistent pair (its decoder would reject others)
    assert all(s.seq is not None for _, s in lap.states)
    assert v.stats()["radio"]["rx_fifo_overflows"] == 0      # drained every pass


def test_garbage_from_the_laptop_is_counted_and_never_stops_the_bridge():
    sched, v = build(airborne=True, seed=2)
    lap = FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    rng = np.random.default_rng(9)

    def spray(now_us):
        v.host.write(bytes(rng.integers(0, 256, int(rng.integers(1, 80)), dtype=np.uint8)))

    sched.every(37_000, spray, name="garbage")
    sched.run_until(3_000_000)
    framer = v.ground.stats()["serial_rx"]
    assert sum(framer[c] for c in ("crc", "cobs", "oversize", "unknown_type",
                                   "bad_payload")) > 20
    drone = v.drone.stats()
    assert drone["failsafe_events"] == 0
    # a burst without a 0x00 merges into the next frame: it costs at most that one frame
    sprays = 3_000_000 // 37_000
    assert drone["pwm_valid"] >= drone["cycles"] - sprays - 5
    assert len(lap.states) > 290


def test_a_newer_pwm_replaces_an_older_unsent_one_so_answers_stay_one_cycle_old():
    """The laptop sends two answers per state, older first: only the newer may go out."""
    sched, v = build(airborne=True)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), extra_stale=True)
    sched.run_until(2_000_000)
    assert set(v.drone.pwm_age_cycles) == {1}
    g = v.ground.stats()
    assert g["payloads_replaced"] >= 195 and g["payloads_queued"] == 2 * g["payloads_replaced"]


def test_without_replacement_the_answers_would_be_stale():
    """Counterfactual for the test above: plain writeAckPayload over-queues, and the answers
    arrive two or more cycles late."""
    sched, v = build(airborne=True)
    v.ground.slot.offer = lambda payload: v.ground_radio.write_ack_payload(1, payload)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), extra_stale=True)
    sched.run_until(2_000_000)
    assert max(int(k) for k in v.drone.stats()["pwm_age_cycles"]) >= 2


def test_a_fast_laptop_never_gets_more_than_one_payload_queued():
    sched, v = build(airborne=True)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), answer_every_state=False, period_us=3_000)
    depth = []
    sched.every(250, lambda now: depth.append(len(v.ground_radio._tx)), name="probe")
    sched.run_until(2_000_000)
    assert max(depth) <= 2                   # one in flight + at most one unsent
    assert v.ground.slot.replaced > 100
    assert max(int(k) for k in v.drone.stats()["pwm_age_cycles"]) <= 2


def test_slot_bookkeeping_against_the_chip():
    """offer/packet_arrived on a bare chip: the FIFO holds at most one unsent payload."""
    from ..radio.conftest import Link

    link = Link()
    slot = AckPayloadSlot(link.rx)
    for k in range(3):
        assert slot.offer(bytes([k]))
    assert slot.replaced == 2 and len(link.rx._tx) == 1
    ok, _ = link.write(b"L")
    assert ok and link.drain_tx() == [b"\x02"]          # the newest one rode on the ACK
    link.drain_rx()
    slot.packet_arrived()
    assert not slot.unsent


def test_frames_of_the_wrong_type_from_the_laptop_are_counted():
    sched, v = build()
    framer = SerialFramer()
    v.host.write(framer.encode(0x54, bytes(28)))          # a 'T' sent the wrong way
    v.host.write(framer.encode(0x48, bytes([1, 1, 1])))   # an 'H' claiming to be the MCU
    v.host.write(framer.encode(FRAME_PWM, b"P" + bytes(10)))   # a PWM out of range: forwarded
    sched.run_until(100_000)
    assert v.ground.stats()["unexpected_frames"] == 2
    assert v.ground.slot.queued == 1
    assert v.drone.decoder.rejected["range"] == 1
