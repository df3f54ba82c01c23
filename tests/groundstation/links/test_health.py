"""The serial link's health definitions (groundstation.links.serial_health docstring) on
scripted byte streams."""

from groundstation.links.serial_health import SerialHealthEstimator
from groundstation.links.serial_link import SerialLink
from protocol.serial_frame import FRAME_TELEMETRY, SerialFramer
from protocol.serial_messages import LinkTelemetry
from tests.groundstation.fake_peer import (
    Answerer,
    HostEnd,
    MemoryLine,
    state_frame,
    state_sample,
)


def feed(link, rx, samples, t0_us=0, period_us=10_000):
    t = t0_us
    for s in samples:
        rx.write(state_frame(s))
        link.poll(t)
        t += period_us
    return t


def new_link(answers, fmt="binary", **kw):
    rx, tx = MemoryLine(), MemoryLine()
    link = answers.attach(SerialLink(HostEnd(rx, tx), fmt=fmt, **kw))
    return link, rx, tx


def test_state_rate_and_loss_from_seq_gaps():
    link, rx, _ = new_link(Answerer())
    seqs = [k for k in range(200) if k % 10 != 3]  # every 10th cycle missing
    t = 0
    for k in seqs:
        rx.write(state_frame(state_sample(seq=k % 256, t_ms=10 * k)))
        link.poll(k * 10_000)
        t = k * 10_000
    h = link.health(t)
    assert h.states_received == 180 and h.states_missed == 20
    assert h.state_rate_hz == 90.0                 # 90 frames in the last second
    assert abs(h.loss_pct - 10.0) < 1e-9
    assert h.duplicates == 0


def test_a_repeated_seq_is_a_duplicate_not_loss_and_long_gaps_use_t_ms():
    link, rx, _ = new_link(Answerer())
    t = feed(link, rx, [state_sample(seq=k, t_ms=10 * k) for k in range(50)])
    rx.write(state_frame(state_sample(seq=49, t_ms=490)))
    link.poll(t)
    assert link.health(t).duplicates == 1
    # 300 cycles later (seq wrapped past 255): seq alone says 44, t_ms says 300
    rx.write(state_frame(state_sample(seq=(49 + 300) % 256, t_ms=490 + 3000)))
    link.poll(t + 3_000_000)
    assert link.health(t + 3_000_000).states_missed == 299


def test_ascii_gives_rate_but_no_loss_figure():
    link, rx, _ = new_link(Answerer(), fmt="ascii", expected_rate_hz=100.0)
    t = 0
    for k in range(200):
        if k % 4:
            rx.write(state_frame(state_sample(seq=k % 256, t_ms=10 * k), "ascii"))
        link.poll(t)
        t += 10_000
    h = link.health(t - 10_000)
    assert h.loss_pct is None and h.states_missed == 0
    assert h.state_rate_hz == 75.0 and abs(h.rate_deficit_pct - 25.0) < 1e-9


def test_ack_age_is_one_cycle_when_every_state_is_answered_and_grows_per_skipped_state():
    link, rx, _ = new_link(Answerer(skip={5, 6, 7}))
    feed(link, rx, [state_sample(seq=k, t_ms=10 * k) for k in range(5)])
    assert link.health(0).ack_age_ms == 10.0
    feed(link, rx, [state_sample(seq=k, t_ms=10 * k) for k in range(5, 9)], t0_us=50_000)
    # when state 8 arrived, the newest P answered state 4: the drone gets a 40 ms old command
    assert link.health(0).ack_age_ms == 40.0


def test_ack_age_in_ascii_uses_laptop_arrival_times():
    link, rx, _ = new_link(Answerer(), fmt="ascii")
    rx.write(state_frame(state_sample(), "ascii"))
    link.poll(0)
    rx.write(state_frame(state_sample(), "ascii"))
    link.poll(12_500)
    assert link.health(12_500).ack_age_ms == 12.5


def test_round_trip_is_first_arm_write_to_first_state_showing_armed():
    # states every 10 ms; the laptop asks to arm from seq 3 on; the drone shows armed at seq 7
    link, rx, _ = new_link(Answerer(command=lambda seq: "arm" if seq >= 3 else "none"))
    samples = [state_sample(seq=k, t_ms=10 * k, armed=k >= 7) for k in range(10)]
    feed(link, rx, samples)
    h = link.health(100_000)
    assert h.rtt_ms == 40.0                  # written at 30 ms (answer to seq 3), seen at 70 ms
    assert h.armed is True


def test_no_round_trip_for_a_command_the_drone_already_shows():
    link, rx, _ = new_link(Answerer(command=lambda seq: "arm"))
    feed(link, rx, [state_sample(seq=k, t_ms=10 * k, armed=True) for k in range(5)])
    assert link.health(50_000).rtt_ms is None


def test_failsafe_countdown_state_and_events():
    link, rx, _ = new_link(Answerer())
    t = feed(link, rx, [state_sample(seq=k, t_ms=10 * k) for k in range(3)])
    last_write = t - 10_000
    assert link.health(last_write + 200_000).failsafe_countdown_s == 0.3
    assert link.health(last_write + 600_000).failsafe_countdown_s == 0.0
    feed(link, rx, [state_sample(seq=3, t_ms=600, failsafe=True),
                    state_sample(seq=4, t_ms=610, failsafe=True),
                    state_sample(seq=5, t_ms=620, failsafe=False),
                    state_sample(seq=6, t_ms=630, failsafe=True)], t0_us=600_000)
    h = link.health(700_000)
    assert h.failsafe is True and h.failsafe_events == 2


def test_ascii_failsafe_events_are_inferred_from_silence_after_pwm():
    est = SerialHealthEstimator("ascii", failsafe_timeout_s=0.5)
    est.on_state(0)
    est.on_pwm_written(1_000)
    assert est.snapshot(400_000, {}).failsafe_events == 0
    assert est.snapshot(600_000, {}).failsafe_events == 1
    assert est.snapshot(900_000, {}).failsafe_events == 1   # the same silence, once
    est.on_state(1_000_000)
    est.on_pwm_written(1_001_000)
    est.on_pwm_written(1_300_000)
    assert est.snapshot(1_700_000, {}).failsafe_events == 1
    assert est.snapshot(1_800_000, {}).failsafe_events == 2


def test_acked_and_lost_from_the_mcu_counters_ignore_payloads_still_in_flight():
    link, rx, _ = new_link(Answerer())
    t = feed(link, rx, [state_sample(seq=k, t_ms=10 * k) for k in range(100)])
    # the MCU saw 97 of our 100 payloads, 2 of them replaced before an ACK took them; the
    # 'T' arrives together with the last state, whose answer is still on its way
    tele = LinkTelemetry(1000, ack_payloads_queued=97, ack_payloads_replaced=2, resyncs=4)
    rx.write(state_frame(state_sample(seq=100, t_ms=1000)))
    rx.write(SerialFramer().encode(FRAME_TELEMETRY, tele.encode()))
    link.poll(t)
    h = link.health(t)
    assert h.sent == 101 and h.acked == 95 and h.lost == 5  # 100 written before the 'T'
    assert h.mcu_resyncs == 4 and h.mcu.ack_payloads_queued == 97
    assert link.health(t).stats()["mcu"]["resyncs"] == 4


def test_state_rate_in_the_first_second_uses_the_time_since_the_first_state():
    est = SerialHealthEstimator("binary")
    for k in range(11):
        est.on_state(5_000_000 + 20_000 * k, seq=k, t_ms=20 * k)
    assert est.snapshot(5_200_000, {}).state_rate_hz == 50.0


def test_round_trip_does_not_count_the_drones_wait_for_its_first_fix():
    # the drone refuses 'arm' until its estimator is ready (first GNSS fix): the laptop keeps
    # sending arm meanwhile, but the round trip starts at the first arm the drone could take
    est = SerialHealthEstimator("binary")
    for k in range(110):                       # 1.1 s of "not ready"
        est.on_state(k * 10_000, seq=k, t_ms=k * 10, armed=False, failsafe=False, ready=False)
        est.on_pwm_written(k * 10_000 + 5_000, "arm")
    est.on_state(1_100_000, seq=110, t_ms=1100, armed=False, failsafe=False, ready=True)
    est.on_pwm_written(1_105_000, "arm")
    est.on_state(1_110_000, seq=111, t_ms=1110, armed=False, failsafe=False, ready=True)
    est.on_state(1_120_000, seq=112, t_ms=1120, armed=True, failsafe=False, ready=True)
    assert est.rtt_ms == 15.0
