"""Pure, sans-IO codecs and link state machines shared by the vehicle and the ground station."""

from protocol.errors import (
    ChecksumError,
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    PresetError,
    ProtocolError,
    QuadstackError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.nrf24 import (
    DATA_RATES_BPS,
    EsbPacket,
    airtime_us,
    decode_on_air,
    encode_on_air,
    esb_crc,
    from_on_air_bytes,
    on_air_bytes,
    preamble_for,
)
from protocol.pwm import (
    PwmCommand,
    PwmSigner,
    PwmVerifier,
    ReplayError,
    decode_pwm,
    encode_pwm,
)
from protocol.serial_frame import Frame, SerialFramer, decode_frame, encode_frame
from protocol.serial_messages import (
    ErrorReport,
    Heartbeat,
    LinkTelemetry,
    decode_message,
    split_state_payload,
)
from protocol.state_packets import StateSample, decode_l, decode_q, decode_state, encode_state

__all__ = [
    "ChecksumError", "ConfigError", "DecodeError", "EncodeError", "FieldRangeError",
    "PresetError", "ProtocolError", "QuadstackError", "TruncatedError", "UnknownTypeError",
    "ReplayError",
    "DATA_RATES_BPS", "EsbPacket", "airtime_us", "decode_on_air", "encode_on_air", "esb_crc",
    "from_on_air_bytes", "on_air_bytes", "preamble_for",
    "PwmCommand", "PwmSigner", "PwmVerifier", "decode_pwm", "encode_pwm",
    "Frame", "SerialFramer", "decode_frame", "encode_frame",
    "ErrorReport", "Heartbeat", "LinkTelemetry", "decode_message", "split_state_payload",
    "StateSample", "decode_l", "decode_q", "decode_state", "encode_state",
]
