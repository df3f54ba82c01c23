"""What each wire format says it carries is what its codecs put on the wire."""

import pytest

from protocol import pwm, state_packets
from protocol.errors import ConfigError, DecodeError, EncodeError
from protocol.pwm import PwmCommand, decode_pwm, encode_pwm
from protocol.serial_messages import Heartbeat, pwm_payload_format, split_state_payload
from protocol.state_packets import StateSample, decode_state, encode_state
from protocol.wire_format import PwmFormat, WireFormat

FULL = StateSample(seq=9, t_ms=4321, roll_rad=0.1, pitch_rad=-0.2, yaw_rad=1.0, p_rad_s=0.3,
                   q_rad_s=-0.4, r_rad_s=0.5, u_m_s=1.5, v_m_s=-0.5, w_m_s=0.2, x_m=3.0,
                   y_m=-4.0, z_m=-2.0, vbat_v=15.0, armed=True, failsafe=False, gnss_fix=True,
                   estimator_ok=True)
KEY = bytes(range(32))

#: the StateSample fields behind each "carries" flag
FIELDS_OF = {"carries_seq": ("seq",), "carries_clock": ("t_ms",),
             "carries_position": ("x_m", "y_m"), "carries_battery": ("vbat_v",),
             "carries_status": ("armed", "failsafe", "gnss_fix", "estimator_ok")}


@pytest.mark.parametrize("fmt", list(WireFormat))
def test_a_decoded_sample_has_exactly_the_fields_the_format_says_it_carries(fmt):
    decoded = decode_state(*encode_state(FULL, fmt), fmt)
    for flag, names in FIELDS_OF.items():
        for name in names:
            assert (getattr(decoded, name) is not None) == getattr(fmt, flag), (flag, name)
    # attitude, rates, velocity and height are in every format
    assert decoded.z_m == pytest.approx(FULL.z_m) and decoded.u_m_s == pytest.approx(1.5)


@pytest.mark.parametrize("fmt", list(WireFormat))
def test_packets_and_the_serial_payload_have_the_formats_lengths(fmt):
    packet_l, packet_q = encode_state(FULL, fmt)
    assert (len(packet_l), len(packet_q)) == fmt.state_packet_lengths
    payload = packet_l + packet_q
    assert len(payload) == fmt.state_payload_length
    assert WireFormat.of_state_payload(payload) is fmt
    assert split_state_payload(payload) == (packet_l, packet_q)


@pytest.mark.parametrize("fmt", list(PwmFormat))
def test_pwm_payloads_have_the_formats_length_and_carry_what_it_says(fmt):
    arm = PwmCommand(5, (1100, 1200, 1300, 1400), "arm")
    if not fmt.carries_command:
        with pytest.raises(EncodeError):
            encode_pwm(arm, fmt, key=KEY, counter=1)
        arm = PwmCommand(5, arm.pwm_us)
    payload = encode_pwm(arm, fmt, key=KEY, counter=1)
    assert len(payload) == fmt.payload_length
    assert pwm_payload_format(payload) is fmt
    decoded = decode_pwm(payload, fmt, key=KEY)
    assert decoded.pwm_us == arm.pwm_us and decoded.command == arm.command
    assert (decoded.seq is not None) == fmt.carries_seq
    if fmt.authenticated:   # a payload signed with another key is refused
        with pytest.raises(DecodeError):
            decode_pwm(payload, fmt, key=bytes(32))


def test_each_link_format_knows_its_pwm_answer_and_its_signed_variant():
    assert WireFormat.BINARY.pwm_format is PwmFormat.BINARY
    assert WireFormat.BINARY.signed_pwm_format.authenticated
    assert WireFormat.ASCII.signed_pwm_format is None
    for fmt in WireFormat:
        assert fmt.carries_command == fmt.pwm_format.carries_command
        assert not fmt.pwm_format.authenticated


@pytest.mark.parametrize("fmt", list(WireFormat))
def test_a_heartbeat_announces_the_format_and_decodes_to_it(fmt):
    payload = Heartbeat("laptop", format=fmt.value).encode()
    assert payload[2] == fmt.heartbeat_code
    assert Heartbeat.decode(payload).format is fmt


def test_a_string_and_its_member_select_the_same_codec():
    for fmt in WireFormat:
        assert encode_state(FULL, fmt.value) == encode_state(FULL, fmt)
        assert state_packets.STATE_CODECS[fmt.value] is state_packets.STATE_CODECS[fmt]
    for fmt in PwmFormat:
        assert pwm.PWM_CODECS[fmt.value] is pwm.PWM_CODECS[fmt]
    assert WireFormat.parse("ascii", error=ConfigError) is WireFormat.ASCII
    assert PwmFormat.parse(WireFormat.BINARY, error=DecodeError) is PwmFormat.BINARY


@pytest.mark.parametrize("bad", ["auth", "BINARY", "", None, 1, ["binary"]])
def test_an_unknown_format_is_the_callers_error_naming_the_value(bad):
    with pytest.raises(ConfigError) as info:
        WireFormat.parse(bad, error=ConfigError, what="format", source="drone", key="fmt")
    assert str(info.value) == f"drone: fmt: format must be 'binary' or 'ascii', not {bad!r}"
    with pytest.raises(EncodeError, match="state format must be 'binary' or 'ascii'"):
        encode_state(FULL, bad)
    with pytest.raises(DecodeError, match="state format must be 'binary' or 'ascii'"):
        decode_state(*encode_state(FULL), bad)
    if bad != "auth":
        with pytest.raises(DecodeError, match=r"PWM format must be one of \('binary', 'ascii', "
                                              r"'auth'\)"):
            decode_pwm(bytes(11), bad)
        with pytest.raises(EncodeError, match="PWM format must be one of"):
            encode_pwm(PwmCommand(1, (1000,) * 4), bad)

