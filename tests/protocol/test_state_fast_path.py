"""The binary state codec's fast paths give exactly what the checked paths give."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import state_packets as sp
from protocol.state_sample import FIELD_NAMES

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
any_float = st.floats(width=64)
wide = st.one_of(st.floats(-1e3, 1e3), any_float)


@st.composite
def samples(draw):
    return sp.StateSample(
        seq=draw(st.integers(0, 10_000)), t_ms=draw(st.integers(0, 1 << 20)),
        roll_rad=draw(wide), pitch_rad=draw(wide), yaw_rad=draw(wide),
        p_rad_s=draw(wide), q_rad_s=draw(wide), r_rad_s=draw(wide),
        u_m_s=draw(wide), v_m_s=draw(wide), w_m_s=draw(wide),
        x_m=draw(st.one_of(st.floats(-1e7, 1e7), any_float)), y_m=draw(wide), z_m=draw(wide),
        vbat_v=draw(st.one_of(st.floats(0, 70), any_float)),
        armed=draw(st.one_of(st.booleans(), st.integers(0, 2))), failsafe=draw(st.booleans()),
        gnss_fix=draw(st.booleans()), estimator_ok=draw(st.booleans()))


@settings(max_examples=500, deadline=None)
@given(samples())
def test_fast_encoder_agrees_with_the_checked_one(sample):
    fast = sp._encode_binary_fast(sample)
    try:
        checked = sp._encode_binary_checked(sample)
    except sp.EncodeError:
        assert fast is None
        return
    if fast is not None:
        assert fast == checked


@settings(max_examples=300, deadline=None)
@given(samples())
def test_fast_decoder_agrees_with_the_per_packet_decoders(sample):
    try:
        l_pkt, q_pkt = sp.encode_state(sample)
    except sp.EncodeError:
        return
    fast = sp.decode_state(l_pkt, q_pkt)
    slow = sp.StateSample(**(sp.decode_l(l_pkt) | sp.decode_q(q_pkt)))
    for name in FIELD_NAMES:
        a, b = getattr(fast, name), getattr(slow, name)
        if isinstance(a, float):
            assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
        else:
            assert a == b


@settings(max_examples=200, deadline=None)
@given(samples())
def test_a_sample_built_from_its_values_is_the_one_the_constructor_builds(sample):
    values = tuple(getattr(sample, name) for name in FIELD_NAMES)
    built = sp.sample_from_values(values)
    assert built == sample
    assert [getattr(built, name) for name in FIELD_NAMES] == list(values)


def test_a_sample_needs_every_field_value():
    import pytest

    values = tuple(range(len(FIELD_NAMES)))
    with pytest.raises(ValueError):
        sp.sample_from_values(values[:-1])
    with pytest.raises(ValueError):
        sp.sample_from_values((*values, 0))


@settings(max_examples=300, deadline=None)
@given(samples(), st.sampled_from(["binary", "ascii"]))
def test_encoding_a_samples_values_is_encoding_the_sample(sample, fmt):
    values = tuple(getattr(sample, name) for name in FIELD_NAMES)
    try:
        expected = sp.encode_state(sample, fmt)
    except sp.EncodeError as exc:
        try:
            sp.encode_state_values(values, fmt)
        except sp.EncodeError as again:
            assert str(again) == str(exc)
            return
        raise AssertionError("the values encoded where the sample did not") from None
    assert sp.encode_state_values(values, fmt) == expected
