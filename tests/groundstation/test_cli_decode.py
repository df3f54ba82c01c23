"""``quadgs decode``: captured bytes to one JSON object, bad bytes to one line and exit 2."""

import json
import math

import pytest

from groundstation.cli.main import main
from protocol import EsbPacket, encode_pwm, on_air_bytes
from protocol.pwm import PwmCommand

BIN_L = "4c 07 d2 04 96 00 1a ff 28 23 0c 00 de ff 30 02 05"
BIN_Q = "51 07 e8 03 06 ff 1e 00 39 30 00 00 7b e5 ff ff 24 fa ff ff 6a 3b"
PWM_FRAME = "0c 50 50 07 dc 05 e6 05 d2 05 e1 05 03 d7 70 00"
KEY = bytes(range(32))


def run(capsys, *argv):
    status = main(["decode", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def decoded(capsys, *argv):
    status, out, err = run(capsys, *argv)
    assert (status, err) == (0, "")
    assert len(out.splitlines()) == 1
    return json.loads(out)


def test_state_pair_decodes_to_the_protocol_example(capsys):
    result = decoded(capsys, "state", "--format", "binary", BIN_L, BIN_Q)
    assert result["seq"] == 7 and result["t_ms"] == 1234
    assert math.degrees(result["yaw_rad"]) == pytest.approx(90.0)
    assert (result["x_m"], result["vbat_v"], result["armed"]) == (12.345, 15.21, True)


@pytest.mark.parametrize("tokens", [
    [BIN_L.replace(" ", "") + BIN_Q.replace(" ", "")],
    (BIN_L + " " + BIN_Q).split(),
    [BIN_L.replace(" ", ":"), BIN_Q.replace(" ", ":")],
])
def test_hex_may_be_one_string_or_tokens_with_or_without_separators(capsys, tokens):
    assert decoded(capsys, "state", *tokens)["seq"] == 7


def test_single_state_packets_and_ascii(capsys):
    assert decoded(capsys, "state", BIN_Q)["packet"] == "Q"
    ascii_l = b"L  5-12 271 -12.34 100.50".hex()
    ascii_q = b"Q   3.20  1.5 -0.3  0.0 -1.2".hex()
    result = decoded(capsys, "state", "--format", "ascii", ascii_l, ascii_q)
    assert result["z_m"] == -1.2 and result["seq"] is None
    assert decoded(capsys, "state", "--format", "ascii", ascii_l)["packet"] == "L"


def test_pwm_formats(capsys):
    result = decoded(capsys, "pwm", "50 07 dc 05 e6 05 d2 05 e1 05 00")
    assert result == {"format": "binary", "seq": 7, "pwm_us": [1500, 1510, 1490, 1505],
                      "command": "none"}
    result = decoded(capsys, "pwm", "--format", "ascii", b"999,000,500,001".hex())
    assert result["pwm_us"] == [1999, 1000, 1500, 1001]


def test_authenticated_pwm_with_and_without_the_key(capsys, tmp_path):
    payload = encode_pwm(PwmCommand(3, (1200,) * 4, "arm"), "auth", key=KEY, counter=9).hex()
    unverified = decoded(capsys, "pwm", "--format", "auth", payload)
    assert (unverified["counter"], unverified["command"], unverified["tag_ok"]) == (9, "arm", None)
    key_file = tmp_path / "pwm.key"
    key_file.write_text(KEY.hex() + "\n")
    key_file.chmod(0o644)  # the key reader the flight uses refuses a key open to others
    status, out, err = run(capsys, "pwm", "--format", "auth", "--key-file", str(key_file),
                           payload)
    assert status == 2 and out == "" and "chmod 600" in err and len(err.splitlines()) == 1
    key_file.chmod(0o600)
    assert decoded(capsys, "pwm", "--format", "auth", "--key-file", str(key_file),
                   payload)["tag_ok"] is True
    key_file.write_text(bytes(32).hex())
    assert decoded(capsys, "pwm", "--format", "auth", "--key-file", str(key_file),
                   payload)["tag_ok"] is False
    key_file.write_text("abcd")
    status, out, err = run(capsys, "pwm", "--format", "auth", "--key-file", str(key_file),
                           payload)
    assert status == 2 and out == "" and len(err.splitlines()) == 1


def test_frame_gives_its_type_and_decoded_payload(capsys):
    result = decoded(capsys, "frame", PWM_FRAME)
    assert (result["type"], result["type_byte"]) == ("P", 0x50)
    assert result["message"]["pwm_us"] == [1500, 1510, 1490, 1505]
    assert decoded(capsys, "frame", PWM_FRAME[:-3])["type"] == "P"  # without the delimiter


def test_frame_of_every_message_type(capsys):
    from protocol import SerialFramer
    from protocol.serial_messages import ErrorReport, Heartbeat, LinkTelemetry
    framer = SerialFramer()
    state = framer.encode(0x53, bytes.fromhex(BIN_L + BIN_Q)).hex()
    assert decoded(capsys, "frame", state)["message"]["vbat_v"] == 15.21
    telemetry = framer.encode(0x54, LinkTelemetry(1000, rx_packets=42).encode()).hex()
    assert decoded(capsys, "frame", telemetry)["message"]["rx_packets"] == 42
    heartbeat = framer.encode(0x48, Heartbeat("ground_mcu", 1, "ascii").encode()).hex()
    assert decoded(capsys, "frame", heartbeat)["message"] == {"role": "ground_mcu",
                                                               "version": 1, "format": "ascii"}
    error = framer.encode(0x45, ErrorReport(4, "radio not found").encode()).hex()
    assert decoded(capsys, "frame", error)["message"] == {"code": 4, "text": "radio not found"}


def test_esb_reports_fields_and_crc(capsys):
    packet = EsbPacket(address=b"QGND1", pid=2, no_ack=False, payload=bytes.fromhex("5007"))
    data = bytearray(on_air_bytes(packet))
    result = decoded(capsys, "esb", data.hex())
    assert result == {"address": b"QGND1".hex(), "pid": 2, "no_ack": False, "length": 2,
                      "payload": "5007", "crc": result["crc"], "crc_ok": True}
    data[-2] ^= 0x10
    assert decoded(capsys, "esb", data.hex())["crc_ok"] is False
    short = EsbPacket(address=b"\x40\x68\x15", pid=0, no_ack=True, payload=b"")
    result = decoded(capsys, "esb", "--address-width", "3", "--crc-size", "1",
                     on_air_bytes(short, 1).hex())
    assert (result["address"], result["no_ack"], result["crc_ok"]) == ("406815", True, True)


@pytest.mark.parametrize("argv", [
    ["state", "4c07"],                                       # too short
    ["state", "zz"],                                          # not hex
    ["state", "4c0"],                                         # odd digit count
    ["state", BIN_Q, BIN_L],                                  # Q then L
    ["state", "--format", "auth", BIN_L],                     # not a state format
    ["pwm", "50 07 dc 05 e6 05 d2 05 e1 05 04"],              # command 4
    ["pwm", "--format", "ascii", "3030"],
    ["frame", PWM_FRAME.replace("d7 70", "d7 71")],           # CRC
    ["frame", PWM_FRAME + " " + PWM_FRAME],                   # two frames
    ["esb", "51474e"],                                        # truncated
])
def test_bad_input_is_one_line_on_stderr_and_exit_2(capsys, argv):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
