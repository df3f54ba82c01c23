"""The ground MCU's stage machine (KTH thesis Figure 22) pairs L and Q and resynchronises."""

from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.mcu.stage_machine import WAIT_L, WAIT_Q, StageMachine
from protocol.state_packets import StateSample, encode_state


def packets(seq, fmt="binary"):
    s = StateSample(seq=seq, t_ms=seq * 10, roll_rad=0.01 * seq, pitch_rad=0.0, yaw_rad=0.0,
                    p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0, u_m_s=0.0, v_m_s=0.0, w_m_s=0.0,
                    x_m=0.0, y_m=0.0, z_m=-1.0, vbat_v=15.0, armed=True, failsafe=False,
                    gnss_fix=True, estimator_ok=True)
    return encode_state(s, fmt)


def test_pairs_flow_through_with_no_resync():
    sm = StageMachine()
    out = []
    for k in range(5):
        l_pkt, q_pkt = packets(k)
        assert sm.feed(l_pkt) is None and sm.stage == WAIT_Q
        out.append(sm.feed(q_pkt))
        assert sm.stage == WAIT_L
    assert out == [packets(k) for k in range(5)]
    assert sm.resyncs == 0 and sm.pairs == 5


def test_lost_q_costs_one_cycle_not_two():
    sm = StageMachine()
    l0, _ = packets(0)
    l1, q1 = packets(1)
    sm.feed(l0)
    assert sm.feed(l1) is None                # expected Q, got L: mismatch ...
    assert sm.resyncs == 1 and sm.stage == WAIT_Q   # ... and this L starts the next pair
    assert sm.feed(q1) == (l1, q1)


def test_lost_l_drops_the_stray_q():
    sm = StageMachine()
    _, q0 = packets(0)
    l1, q1 = packets(1)
    assert sm.feed(q0) is None and sm.stage == WAIT_L
    assert sm.resyncs == 1 and sm.dropped == 1
    sm.feed(l1)
    assert sm.feed(q1) == (l1, q1)


def test_binary_q_of_another_cycle_is_a_mismatch():
    sm = StageMachine("binary")
    l0, _ = packets(0)
    _, q1 = packets(1)
    sm.feed(l0)
    assert sm.feed(q1) is None
    assert sm.resyncs == 1 and sm.stage == WAIT_L


def test_ascii_checks_keys_only():
    sm = StageMachine("ascii")
    l0, _ = packets(0, "ascii")
    _, q1 = packets(1, "ascii")
    sm.feed(l0)
    assert sm.feed(q1) == (l0, q1)            # no seq in ascii: cannot tell


def test_unknown_keys_and_empty_packets_are_dropped():
    sm = StageMachine()
    l0, q0 = packets(0)
    for junk in (b"", b"\x00", b"Zebra"):
        assert sm.feed(junk) is None
    sm.feed(l0)
    assert sm.feed(b"X" * 22) is None and sm.stage == WAIT_L
    assert sm.resyncs == 4


@given(st.lists(st.tuples(st.booleans(), st.booleans()), max_size=60))
def test_pairs_are_exactly_the_cycles_whose_l_and_q_both_arrived(arrivals):
    """Reference: cycle k yields a pair iff L_k and Q_k both arrived (they are then adjacent)."""
    sm = StageMachine()
    out = []
    for k, (got_l, got_q) in enumerate(arrivals):
        l_pkt, q_pkt = packets(k % 256)
        for ok, pkt in ((got_l, l_pkt), (got_q, q_pkt)):
            if ok and (pair := sm.feed(pkt)) is not None:
                out.append(pair)
    expected = [packets(k % 256) for k, (a, b) in enumerate(arrivals) if a and b]
    assert out == expected
    # every packet is either in a pair, dropped, or the L still waiting for its Q
    total = sum(a + b for a, b in arrivals)
    waiting = 1 if sm.stage == WAIT_Q else 0
    assert sm.dropped == total - 2 * sm.pairs - waiting
    # one mismatch drops one or two packets (a waiting L and a stray Q)
    assert (sm.dropped + 1) // 2 <= sm.resyncs <= sm.dropped
