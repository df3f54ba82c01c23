"""The DBC codec against byte layouts packed by hand from the VBOX 3i manual's tables and the
test car's DBC (struct, not cantools), the PROTOCOL.md §6 conventions, and bad input."""

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.can_dbc import (
    KNOT_M_S,
    CanDbcCodec,
    ChassisYawAccelFrame,
    OtherDbcFrame,
    UnknownCanFrame,
    VboxAltitudeFrame,
    VboxLatitudeFrame,
    VboxLongitudeFrame,
    WheelSpeedFrame,
)
from protocol.errors import (
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
)

#: Half a bit of each signal the tests compare.
LAT_LSB_DEG = 1e-5 / 60.0
HEADING_LSB_RAD = math.radians(0.01)


@pytest.fixture(scope="module")
def codec():
    return CanDbcCodec.load()


def vbox_301(sats: int, centi_s: int, lat_min_e5: int) -> bytes:
    """0x301 as the manual lays it out: sats (u8), time since midnight (u24, 10 ms), latitude
    (i32, minutes * 1e5), all big-endian."""
    return bytes([sats]) + centi_s.to_bytes(3, "big") + struct.pack(">i", lat_min_e5)


def test_shipped_dbcs_name_the_vbox_and_chassis_identifiers(codec):
    assert codec.frame_ids == (0x180, 0x181, *range(0x301, 0x30A))
    assert codec.message_name(0x302) == "VBOX_2"


def test_vbox_latitude_frame_decodes_a_hand_packed_frame(codec):
    # 55.8712 deg N = 3352.272 min; 09:00:00.25 UTC
    data = vbox_301(11, 3_240_025, 335_227_200)
    frame = codec.decode(0x301, data)
    assert frame == VboxLatitudeFrame(11, pytest.approx(32400.25), pytest.approx(55.8712))
    assert frame.has_fix


def test_southern_latitudes_are_negative(codec):
    frame = codec.decode(0x301, vbox_301(8, 0, -200_000_000))
    assert frame.lat_deg == pytest.approx(-2000.0 / 60.0)


def test_longitude_is_west_positive_on_the_wire_and_east_positive_out(codec):
    # 12.864 deg E, 25.5 kn, heading 271.37 deg
    east_min_e5 = round(12.864 * 60 * 1e5)
    data = struct.pack(">iHH", -east_min_e5, 2550, 27137)
    frame = codec.decode(0x302, data)
    assert frame.lon_deg == pytest.approx(12.864, abs=LAT_LSB_DEG)
    assert frame.speed_m_s == pytest.approx(25.5 * 1852 / 3600)
    assert frame.heading_rad == pytest.approx(math.radians(271.37))
    _, wire = codec.encode(VboxLongitudeFrame(12.864, 25.5 * KNOT_M_S, math.radians(271.37)))
    assert wire == data


def test_altitude_frame_decodes_signed_24_bit_centimetres(codec):
    # altitude bytes 0-2, vertical velocity 3-4, byte 5 unused, status bytes 6 and 7
    data = (-1234).to_bytes(3, "big", signed=True) + struct.pack(">h", 150) + bytes([0, 7, 0x11])
    frame = codec.decode(0x303, data)
    assert frame == VboxAltitudeFrame(pytest.approx(-12.34), pytest.approx(1.5), 7, 0x11)


def test_fewer_than_three_satellites_send_a_zeroed_0x301_and_no_latitude(codec):
    arbitration_id, data = codec.encode(VboxLatitudeFrame(2, 32400.0, 55.87))
    assert (arbitration_id, data) == (0x301, bytes([2, 0, 0, 0, 0, 0, 0, 0]))
    decoded = codec.decode(0x301, data)
    assert decoded.lat_deg is None and not decoded.has_fix
    # whatever the other bytes hold, two satellites is no fix
    assert codec.decode(0x301, vbox_301(2, 100, 335_227_200)).lat_deg is None


def test_chassis_yaw_rate_and_lateral_acceleration_flip_from_iso_8855_to_ned(codec):
    # a right turn: NED yaw rate +10 deg/s, rightward 3 m/s^2 -> the wire's z-up -10 and -3
    frame = ChassisYawAccelFrame(math.radians(10.0), 1.25, 3.0, 9)
    arbitration_id, data = codec.encode(frame)
    yaw, ax, ay, counter = struct.unpack("<hhhH", data)
    assert (arbitration_id, yaw, ax, ay, counter & 0xF) == (0x180, -1000, 1250, -3000, 9)
    assert codec.decode(0x180, data) == ChassisYawAccelFrame(
        pytest.approx(math.radians(10.0)), pytest.approx(1.25), pytest.approx(3.0), 9)


def test_wheel_speeds_are_centi_km_h_little_endian(codec):
    data = struct.pack("<HHHH", 3600, 7200, 0, 65535)
    frame = codec.decode(0x181, data)
    assert frame == WheelSpeedFrame(pytest.approx(10.0), pytest.approx(20.0), 0.0,
                                    pytest.approx(655.35 / 3.6))


def test_heading_just_below_360_goes_out_as_zero(codec):
    _, data = codec.encode(VboxLongitudeFrame(0.0, 0.0, math.radians(359.997)))
    assert data[6:8] == b"\x00\x00"


@settings(max_examples=200, deadline=None)
@given(lat=st.floats(-89.99, 89.99), lon=st.floats(-179.99, 179.99),
       speed=st.floats(0.0, 300.0), heading=st.floats(0.0, 2 * math.pi - 1e-3),
       yaw=st.floats(-5.0, 5.0), acc=st.floats(-30.0, 30.0), counter=st.integers(0, 15),
       wheel=st.floats(0.0, 180.0))
def test_every_typed_frame_survives_encode_decode_to_half_a_bit(codec, lat, lon, speed,
                                                                heading, yaw, acc, counter,
                                                                wheel):
    def back(frame):
        return codec.decode(*codec.encode(frame))

    assert back(VboxLatitudeFrame(9, 100.5, lat)).lat_deg == pytest.approx(
        lat, abs=LAT_LSB_DEG / 2 + 1e-12)
    lon_frame = back(VboxLongitudeFrame(lon, speed, heading))
    assert lon_frame.lon_deg == pytest.approx(lon, abs=LAT_LSB_DEG / 2 + 1e-12)
    assert lon_frame.speed_m_s == pytest.approx(speed, abs=0.005 * KNOT_M_S + 1e-9)
    wrapped = (lon_frame.heading_rad - heading + math.pi) % (2 * math.pi) - math.pi
    assert abs(wrapped) <= HEADING_LSB_RAD / 2 + 1e-9
    chassis = back(ChassisYawAccelFrame(yaw, acc, -acc, counter))
    assert chassis.yaw_rate_rad_s == pytest.approx(yaw, abs=math.radians(0.005) + 1e-12)
    assert chassis.accel_lat_m_s2 == pytest.approx(-acc, abs=0.0005 + 1e-12)
    assert chassis.counter == counter
    assert back(WheelSpeedFrame(wheel, 0, 0, 0)).front_left_m_s == pytest.approx(
        wheel, abs=0.005 / 3.6 + 1e-12)


@pytest.mark.parametrize("length", [0, 1, 7, 9, 64])
def test_a_payload_of_the_wrong_length_is_a_truncation_error(codec, length):
    with pytest.raises(TruncatedError, match="0x180"):
        codec.decode(0x180, bytes(length))


def test_a_heading_beyond_its_dbc_range_is_a_field_range_error(codec):
    with pytest.raises(FieldRangeError, match="Heading"):
        codec.decode(0x302, struct.pack(">iHH", 0, 0, 40000))


def test_identifiers_no_dbc_names_and_29_bit_frames_decode_as_unknown(codec):
    assert codec.decode(0x123, b"\x01\x02") == UnknownCanFrame(0x123, False, 2)
    assert codec.decode(0x301, bytes(8), is_extended_id=True) == UnknownCanFrame(0x301, True,
                                                                                 8)


def test_a_vbox_frame_without_a_typed_frame_decodes_its_signals_by_name(codec):
    frame = codec.decode(0x307, struct.pack(">hhhh", 100, -250, 0, 3600))
    assert isinstance(frame, OtherDbcFrame) and frame.name == "VBOX_7"
    assert frame.signals["Yaw_Rate"] == pytest.approx(-2.5)


@settings(max_examples=300, deadline=None)
@given(arbitration_id=st.sampled_from([0x180, 0x181, *range(0x301, 0x30A), 0x7FF]),
       data=st.binary(max_size=12))
def test_any_payload_decodes_or_raises_a_decode_error(codec, arbitration_id, data):
    try:
        codec.decode(arbitration_id, data)
    except DecodeError:
        pass


@pytest.mark.parametrize("frame, match", [
    (WheelSpeedFrame(-1.0, 0, 0, 0), "WheelFL"),
    (VboxLongitudeFrame(0.0, float("nan"), 0.0), "0x302"),
    (ChassisYawAccelFrame(0.0, 0.0, 0.0, 16), "Counter"),
    (VboxLatitudeFrame(9, 0.0, None), "latitude"),
    (VboxLatitudeFrame(9, 0.0, 91.0), "Latitude"),
])
def test_values_that_cannot_be_encoded_are_encode_errors(codec, frame, match):
    with pytest.raises(EncodeError, match=match):
        codec.encode(frame)


# --- loading DBC files -----------------------------------------------------------------------

CHASSIS_IN_MILLIDEGREES = """VERSION ""
NS_ :
BS_:
BU_: ESC
BO_ 384 ESC_YawAccel: 8 ESC
 SG_ YawRate : 0|16@1- (0.001,0) [-32.768|32.767] "deg/s" Vector__XXX
 SG_ AccelX : 16|16@1- (0.001,0) [-32.768|32.767] "m/s2" Vector__XXX
 SG_ AccelY : 32|16@1- (0.001,0) [-32.768|32.767] "m/s2" Vector__XXX
 SG_ Counter : 48|4@1+ (1,0) [0|15] "" Vector__XXX
BO_ 1024 Extra: 2 ESC
 SG_ Thing : 0|16@1+ (1,0) [0|65535] "" Vector__XXX
"""

#: The official VBOX DBC's habit: mph and km/h on the same bits.
OVERLAPPING = """VERSION ""
NS_ :
BS_:
BU_: VBOX
BO_ 770 VBOX_2: 8 VBOX
 SG_ Longitude : 7|32@0- (1E-005,0) [-10800|10800] "min" Vector__XXX
 SG_ Velocity_Kts : 39|16@0+ (0.01,0) [0|655.35] "kn" Vector__XXX
 SG_ Velocity_Kmh : 39|16@0+ (0.0185,0) [0|1212] "km/h" Vector__XXX
 SG_ Heading : 55|16@0+ (0.01,0) [0|359.99] "deg" Vector__XXX
"""


def test_a_users_dbc_replaces_a_message_and_adds_new_ones(tmp_path):
    path = tmp_path / "mine.dbc"
    path.write_text(CHASSIS_IN_MILLIDEGREES)
    codec = CanDbcCodec.load([path])
    assert 0x400 in codec.frame_ids and 0x302 in codec.frame_ids
    data = struct.pack("<hhhH", -10_000, 0, 0, 0)  # 10 deg/s counter-clockwise at 0.001
    assert codec.decode(0x180, data).yaw_rate_rad_s == pytest.approx(math.radians(10.0))
    only_mine = CanDbcCodec.load([path], shipped=False)
    assert only_mine.frame_ids == (0x180, 0x400)


@pytest.mark.parametrize("text, match", [
    (OVERLAPPING, "overlap"),
    ("this is not a DBC\n", "not a usable DBC"),
    (CHASSIS_IN_MILLIDEGREES.replace("SG_ Counter", "SG_ Count"), "lacks Counter"),
])
def test_an_unusable_dbc_is_a_one_line_config_error_naming_the_file(tmp_path, text, match):
    path = tmp_path / "bad.dbc"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        CanDbcCodec.load([path])
    assert "bad.dbc" in str(info.value) and "\n" not in str(info.value)


def test_a_missing_dbc_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read DBC file"):
        CanDbcCodec.load([tmp_path / "nope.dbc"])
