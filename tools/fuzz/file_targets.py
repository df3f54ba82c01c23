"""Fuzz harnesses of the file readers and the text the command lines take: CAN logs in each
python-can format (and gzip), vehicle presets, course files, the telemetry log and the serial
traffic log, key files, key scripts and loss models.

A file reader is fuzzed through its file: the input is written to a scratch file with the
reader's suffix and opened by path, exactly as a user's file would be, so the decoding of the
bytes (text encodings, gzip) is fuzzed as well.  The scratch folder is in memory (``/dev/shm``)
where the machine has one.
"""

from __future__ import annotations

import functools
import gzip
import os
import shutil
import tempfile
from importlib import resources
from pathlib import Path

from protocol.errors import ConfigError, DecodeError

from .harness import Harness, InvariantViolation

#: Caller time far past any log, so one poll takes every frame.
_END_OF_TIME_US = 1 << 62
#: Log suffixes fuzzed one by one (python-can's readers; see groundstation.can.log_reader).
CAN_LOG_SUFFIXES = (".asc", ".blf", ".csv", ".log", ".trc")


@functools.cache
def _scratch_dir() -> Path:
    base = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
    folder = Path(tempfile.mkdtemp(prefix="quadstack-fuzz-", dir=base))
    import atexit

    atexit.register(shutil.rmtree, folder, True)
    return folder


def _scratch(name: str, data: bytes) -> Path:
    path = _scratch_dir() / name
    path.write_bytes(data)
    return path


# ------------------------------------------------------------------ CAN logs


@functools.cache
def _can_codec():
    from protocol.can_dbc import CanDbcCodec

    return CanDbcCodec.load()


def _replay(path: Path) -> None:
    """A log through the whole replay path: reader, frame decoding, measurement assembly;
    every frame read is decoded, rejected or unknown, and the summary is one line."""
    from groundstation.can.source import open_car_source

    try:
        source = open_car_source(path, codec=_can_codec())
    except ConfigError:
        return
    try:
        while not source.done:
            source.poll(_END_OF_TIME_US)
        stats = source.stats
        _ = source.error
        if "\n" in source.summary():
            raise InvariantViolation("the replay summary is not one line")
    finally:
        source.close()
    accounted = stats.frames_decoded + stats.frames_rejected + stats.unknown_ids \
        + stats.error_frames
    if accounted != stats.frames_read:
        raise InvariantViolation(f"{stats.frames_read} frames read, {accounted} accounted for")


def _can_log(suffix: str, data: bytes) -> None:
    _replay(_scratch(f"log{suffix}", data))


def _can_log_gz(data: bytes) -> None:
    """The first byte picks the format; the rest is the gzip file."""
    if not data:
        return
    suffix = CAN_LOG_SUFFIXES[data[0] % len(CAN_LOG_SUFFIXES)]
    _replay(_scratch(f"log{suffix}.gz", data[1:]))


#: The longest CAN log input, bytes: a header and a dozen or more frames, enough for every
#: path of the readers (header, frames, a bad record and the resync after it, a cut-off end)
#: and of the replay (a VBOX epoch, chassis and wheel frames, foreign and short frames); a
#: longer log only repeats frames, at the reader's cost per line.
CAN_LOG_MAX_INPUT = 1024
#: The seed drive's first frames: a VBOX epoch, chassis and wheel frames.
SEED_LOG_FRAMES = 22
#: An ASC seed's header date: the drive's start (``tools.make_car_log.LOG_START_UTC``).
ASC_SEED_DATE = b"date Wed Feb 14 09:00:00.000 2024"


@functools.cache
def _seed_drive() -> tuple:
    """The frames of a 1 s synthetic drive with a foreign 29-bit frame and one of the wrong
    length (``can.Message`` objects, in time order)."""
    import can

    from tools.make_car_log import Blemishes, make_car_log

    path = _scratch_dir() / "seed-drive.blf"
    make_car_log(1, path, duration_s=1.0,
                 blemishes=Blemishes(foreign_traffic=True, bad_dlc_frames=1))
    with can.BLFReader(path) as frames:
        drive = tuple(frames)
    path.unlink()
    return drive


def _can_log_bytes(suffix: str, frames) -> bytes:
    """``frames`` as a log in one format within :data:`CAN_LOG_MAX_INPUT` (a text log cut
    after its last whole line there; a TRC log without the writer's plain comment lines,
    which the reader skips)."""
    from tools.make_car_log import write_messages

    path = _scratch_dir() / f"seed{suffix}"
    write_messages(frames, path)
    data = path.read_bytes()
    path.unlink()
    if suffix == ".trc":
        data = b"".join(line for line in data.splitlines(keepends=True)
                        if not line.startswith(b";") or line.startswith(b";$"))
    if suffix == ".asc" and data.startswith(b"date "):
        # python-can dates the file by the wall clock; the seeds must not change with it
        data = ASC_SEED_DATE + data[data.index(b"\n"):]
    if len(data) > CAN_LOG_MAX_INPUT and suffix != ".blf":
        data = data[:data.rindex(b"\n", 0, CAN_LOG_MAX_INPUT) + 1]
    return data


@functools.cache
def _can_log_seeds(suffix: str) -> tuple[bytes, ...]:
    """The drive's first frames; its later ones with the blemishes; the first seed cut in
    half (a log that ends mid-record)."""
    drive = _seed_drive()
    head = drive[:SEED_LOG_FRAMES]
    tail = drive[SEED_LOG_FRAMES // 2:SEED_LOG_FRAMES] + tuple(
        m for m in drive[SEED_LOG_FRAMES:] if m.is_extended_id or m.dlc != 8)
    first = _can_log_bytes(suffix, head)
    return first, _can_log_bytes(suffix, tail), first[:len(first) // 2]


def _can_log_gz_seeds() -> list[bytes]:
    return [bytes([i]) + gzip.compress(_can_log_seeds(suffix)[0], mtime=0)
            for i, suffix in enumerate(CAN_LOG_SUFFIXES)]


# ------------------------------------------------------------------ presets and courses


def _preset(data: bytes) -> None:
    from protocol.preset import load_preset

    load_preset(_scratch("preset.toml", data))


def _preset_seeds() -> list[bytes]:
    folder = resources.files("protocol") / "presets"
    return [(folder / f"{name}.toml").read_bytes() for name in ("kth", "ae353", "borgwarner")]


def _course(data: bytes) -> None:
    from groundstation.missions.course import load_course

    course = load_course(_scratch("course.toml", data))
    course.waypoints_ned_m()
    course.path_length_m()


def _course_seeds() -> list[bytes]:
    folder = resources.files("groundstation.missions") / "courses"
    return [(folder / name).read_bytes() for name in
            ("example_gates.toml", "leuven_group14.toml", "wpi_capture.toml")]


# ------------------------------------------------------------------ logs we write


#: The longest telemetry log input: a few of the longest records (8 + 280 bytes) and more of
#: the usual ones; the reader does the same for every record after that.
TLOG_MAX_INPUT = 1024


def _tlog(data: bytes) -> None:
    """The telemetry log read back: every record before a torn one, never an exception."""
    from groundstation.telemetry.tlog import read_tlog

    read_tlog(_scratch("flight.tlog", data))


@functools.cache
def _tlog_seed() -> bytes:
    from groundstation.telemetry.tlog import TelemetryLogger, TlogWriter
    from protocol.state_packets import StateSample

    path = _scratch_dir() / "seed.tlog"
    logger = TelemetryLogger(TlogWriter(path), epoch_us=1_760_000_000_000_000)
    sample = StateSample(seq=1, t_ms=10, roll_rad=0.1, pitch_rad=-0.1, yaw_rad=1.0, p_rad_s=0.0,
                         q_rad_s=0.0, r_rad_s=0.0, u_m_s=0.5, v_m_s=0.0, w_m_s=0.0, x_m=1.0,
                         y_m=2.0, z_m=-1.0, vbat_v=15.0, armed=True, failsafe=False,
                         gnss_fix=True, estimator_ok=True)
    for i in range(3):
        logger.state(i * 10_000, sample, armed=True)
        logger.pwm(i * 10_000, (1500, 1510, 1490, 1505))
    logger.text(30_000, "mode HOVER (h)")
    logger.value(30_000, "loop_p99", 10.5)
    logger.close()
    data = path.read_bytes()
    path.unlink()
    return data


def _traffic(data: bytes) -> None:
    """The serial traffic log's lines (as a reader opening it as UTF-8 text would see them)."""
    from groundstation.telemetry.traffic_log import parse_traffic_line

    for line in data.decode("utf-8", "replace").splitlines():
        try:
            parse_traffic_line(line)
        except DecodeError:
            pass


_TRAFFIC_SEED = (b"# quadstack serial traffic: t_us dir kind hex\n"
                 b"1000 tx H 000101\n"
                 b"12000 rx S 4c07d20496001aff28230c00deff300205"
                 b"5107e80306ff1e00393000007be5ffff24faffff6a3b\n"
                 b"12500 tx P 5007dc05e605d205e10500\n"
                 b"13000 rx drop:crc -\n")


# ------------------------------------------------------------------ keys and arguments


def _pwm_key(data: bytes) -> None:
    from protocol.pwm_key import read_pwm_key

    path = _scratch("pwm.key", data)
    os.chmod(path, 0o600)
    read_pwm_key(path)


def _signing_key(data: bytes) -> None:
    from protocol.mavlink import SigningKey

    path = _scratch("signing.key", data)
    SigningKey.read(path)


def _key_script(data: bytes) -> None:
    from groundstation.teleop.script import parse_key_script

    text = data.decode("utf-8", "replace")
    script = parse_key_script(text, key_interval_s=(data[0] % 8) / 4 if data else 1.0)
    if len(script.presses) > 1000 * len(data):
        raise InvariantViolation(f"{len(data)} bytes of script made {len(script.presses)} "
                                 "presses")


def _loss(data: bytes) -> None:
    import numpy as np

    from firmware_sim.radio.loss import LossProcess, parse_loss

    spec = parse_loss(data.decode("utf-8", "replace"))
    process = LossProcess(spec, np.random.default_rng(0))
    for t_us in range(0, 50_000, 5_000):
        process.frame_lost(t_us)
    if spec.ber:
        process.error_mask(300)


_CONFIG = (ConfigError,)


def harnesses() -> list[Harness]:
    logs = [Harness(f"can.log{suffix}", functools.partial(_can_log, suffix),
                    functools.partial(_can_log_seeds, suffix), max_len=CAN_LOG_MAX_INPUT,
                    budget_s=2.0,
                    what=f"CanLogReader ({suffix}) -> frames -> car measurements")
            for suffix in CAN_LOG_SUFFIXES]
    return [
        *logs,
        Harness("can.log.gz", _can_log_gz, _can_log_gz_seeds, max_len=CAN_LOG_MAX_INPUT,
                budget_s=2.0,
                what="the same, gzip-compressed (first byte: the format)"),
        Harness("preset.file", _preset, _preset_seeds, (ConfigError,), max_len=8192,
                what="protocol.preset.load_preset of a TOML file"),
        Harness("course.file", _course, _course_seeds, (ConfigError,), max_len=8192,
                what="groundstation.missions.course.load_course of a TOML file"),
        Harness("tlog.read", _tlog, lambda: [_tlog_seed(), _tlog_seed()[:-7]],
                max_len=TLOG_MAX_INPUT,
                what="groundstation.telemetry.tlog.read_tlog: a torn or garbled tlog"),
        Harness("traffic.lines", _traffic, lambda: [_TRAFFIC_SEED], max_len=2048,
                what="parse_traffic_line over a serial traffic log's lines"),
        Harness("key.pwm", _pwm_key, lambda: [b"00" * 32 + b"\n", bytes(range(48, 112))],
                _CONFIG, max_len=256, what="protocol.pwm_key.read_pwm_key"),
        Harness("key.signing", _signing_key, lambda: [b"ab" * 32 + b"\n", b"passphrase\n"],
                _CONFIG, max_len=256, what="protocol.mavlink.SigningKey.read"),
        Harness("args.keys", _key_script,
                lambda: [b"t,space*5,w*3,h,l", b"\x04t,wait:2.5,r,h,l,esc"], _CONFIG,
                max_len=256, what="groundstation.teleop.script.parse_key_script (--keys)"),
        Harness("args.loss", _loss,
                lambda: [b"iid:p=0.1,ber=1e-5", b"ge:p_good=0.01,p_bad=0.95,good_ms=450,"
                         b"bad_ms=50", b"ber:1e-4", b"none"], _CONFIG, max_len=128,
                what="firmware_sim.radio.loss.parse_loss (--loss) and the process it makes"),
    ]
