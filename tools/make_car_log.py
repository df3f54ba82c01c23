"""Write a synthetic test-car drive as a CAN log, in any python-can format, and its truth CSV.

::

    python tools/make_car_log.py --seed 1 --duration 120 --out drive.blf --truth drive_truth.csv

The drive and its sensor errors come from :mod:`tools.car_drive` and :mod:`tools.car_sensors`;
each measurement is encoded with the DBC codec (:mod:`protocol.can_dbc`) as the car's bus
carries it (PROTOCOL.md §6): a VBOX epoch at 10 Hz as 0x301, 0x302 and 0x303,
:data:`EPOCH_FRAME_SPACING_US` apart (0x301 alone, zeroed, without a fix), and the chassis
frames 0x180 (with its alive counter) and 0x181 at 100 Hz. The log's format follows the suffix
of ``--out`` (``.asc .blf .csv .log .trc``, each optionally ``.gz``); its first frame is the
drive's t = 0 at :data:`LOG_START_UTC`, so a replay re-based to its first frame is on the
truth's clock.

Blemishes for robustness tests, off by default: ``--drop P`` loses each frame with probability
P; ``--foreign-traffic`` adds other ECUs' frames (identifiers no DBC here names, one of them
29-bit); ``--bad-dlc N`` sends N of the 0x180 frames two bytes short; ``--gnss-outage A:B``
gives the VBOX fewer than 3 satellites from A to B seconds.  Their random draws come from a
generator of their own, so a blemished log is the clean one minus or plus exactly those frames.
"""

from __future__ import annotations

import gzip
import os
import shutil
import sys
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import can
import numpy as np

# Run as a script (python tools/make_car_log.py), the repository root is not on the path.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from groundstation.can.log_reader import log_format_for  # noqa: E402
from groundstation.follow.measurements import (  # noqa: E402
    CarMeasurement,
    ChassisMotion,
    GnssFix,
    WheelSpeeds,
)
from protocol.can_dbc import (  # noqa: E402
    CanDbcCodec,
    ChassisYawAccelFrame,
    VboxAltitudeFrame,
    VboxLatitudeFrame,
    VboxLongitudeFrame,
    WheelSpeedFrame,
)
from protocol.cli import (  # noqa: E402
    OneLineParser,
    nonneg_int,
    positive_float,
    probability,
    run_cli,
)
from protocol.errors import ConfigError  # noqa: E402
from tools.car_drive import generate_drive, write_truth_csv  # noqa: E402
from tools.car_sensors import SensorModel, car_measurements  # noqa: E402

#: The log's t = 0: a winter morning on the ice.
LOG_START_UTC = datetime(2024, 2, 14, 9, 0, 0, tzinfo=UTC)
#: 0x301, 0x302 and 0x303 of one epoch follow each other this far apart.
EPOCH_FRAME_SPACING_US = 2_000
#: Other ECUs on the bus (identifiers none of our DBCs names): (id, extended, period µs).
FOREIGN_TRAFFIC = ((0x0C9, False, 10_000), (0x3E9, False, 100_000),
                   (0x18FEF100, True, 1_000_000))
#: The blemish generator is child 3 of the seed's SeedSequence: car_drive's sensors use 0-2.
_BLEMISH_STREAM = 3


@dataclass(frozen=True)
class Blemishes:
    """What goes wrong on the bus or in the logger (see the module docstring)."""

    drop_fraction: float = 0.0
    foreign_traffic: bool = False
    bad_dlc_frames: int = 0


@dataclass(frozen=True)
class LogSummary:
    """What was written: frames by kind, and the blemishes' counts."""

    path: Path
    frames: int
    gnss_epochs: int
    chassis_frames: int
    wheel_frames: int
    dropped: int
    foreign: int
    bad_dlc: int

    def line(self) -> str:
        text = (f"{self.path}: {self.frames} frames ({self.gnss_epochs} GNSS epochs, "
                f"{self.chassis_frames} chassis, {self.wheel_frames} wheel)")
        extras = [f"{n} {what}" for n, what in ((self.dropped, "dropped"),
                                                 (self.foreign, "foreign"),
                                                 (self.bad_dlc, "with a bad DLC")) if n]
        return text + (f"; {', '.join(extras)}" if extras else "")


def measurement_frames(m: CarMeasurement, *,
                       latency_s: float) -> list[tuple[int, object]]:
    """The typed frames one measurement goes out as, with their bus times (µs)."""
    match m:
        case ChassisMotion():
            return [(m.t_us, ChassisYawAccelFrame(m.yaw_rate_rad_s, m.accel_lon_m_s2,
                                                  m.accel_lat_m_s2, m.counter % 16))]
        case WheelSpeeds():
            return [(m.t_us, WheelSpeedFrame(m.front_left_m_s, m.front_right_m_s,
                                             m.rear_left_m_s, m.rear_right_m_s))]
        case GnssFix() if not m.usable:
            return [(m.t_us, VboxLatitudeFrame(m.satellites, 0.0, None))]
        case GnssFix():
            fix_s = LOG_START_UTC.timestamp() + m.t_us * 1e-6 - latency_s
            tod_s = round(fix_s % 86_400.0, 2)
            step = EPOCH_FRAME_SPACING_US
            return [(m.t_us, VboxLatitudeFrame(m.satellites, tod_s, m.lat_deg)),
                    (m.t_us + step, VboxLongitudeFrame(m.lon_deg, m.speed_m_s, m.heading_rad)),
                    (m.t_us + 2 * step, VboxAltitudeFrame(m.alt_m))]
    raise TypeError(f"not a car measurement: {m!r}")


def _message(t_us: int, arbitration_id: int, data: bytes, extended: bool = False) -> can.Message:
    return can.Message(timestamp=LOG_START_UTC.timestamp() + t_us * 1e-6,
                       arbitration_id=arbitration_id, is_extended_id=extended,
                       dlc=len(data), data=data)


def bus_messages(measurements: Iterable[CarMeasurement], codec: CanDbcCodec, *,
                 latency_s: float, duration_us: int, blemishes: Blemishes,
                 rng: np.random.Generator, counts: dict[str, int]) -> list[can.Message]:
    """The drive's frames as python-can messages in time order, blemished as asked."""
    timed: list[tuple[int, int, can.Message]] = []
    for m in measurements:
        for t_us, frame in measurement_frames(m, latency_s=latency_s):
            arbitration_id, data = codec.encode(frame)
            timed.append((t_us, len(timed), _message(t_us, arbitration_id, data)))
    if blemishes.bad_dlc_frames:
        chassis = [i for i, (_, _, msg) in enumerate(timed)
                   if msg.arbitration_id == ChassisYawAccelFrame.FRAME_ID]
        picks = np.linspace(0, len(chassis) - 1, blemishes.bad_dlc_frames + 2)[1:-1]
        for i in sorted({chassis[int(p)] for p in picks}):
            t_us, seq, msg = timed[i]
            timed[i] = (t_us, seq, _message(t_us, msg.arbitration_id, bytes(msg.data[:6])))
            counts["bad_dlc"] += 1
    if blemishes.foreign_traffic:
        for arbitration_id, extended, period_us in FOREIGN_TRAFFIC:
            for t_us in range(period_us // 2, duration_us, period_us):
                data = rng.integers(0, 256, 8, dtype=np.uint8).tobytes()
                timed.append((t_us, len(timed), _message(t_us, arbitration_id, data, extended)))
                counts["foreign"] += 1
    timed.sort(key=lambda item: item[:2])
    keep = rng.random(len(timed)) >= blemishes.drop_fraction
    counts["dropped"] += int(np.count_nonzero(~keep))
    return [msg for (_, _, msg), k in zip(timed, keep, strict=True) if k]


def write_messages(messages: Iterable[can.Message], path: Path) -> None:
    """Write with python-can's writer for the suffix (BLF into gzip by way of a temporary
    file: python-can's BLF writer must seek back to its header, which gzip cannot)."""
    fmt, gz = log_format_for(path)
    if not (gz and fmt.binary):
        with can.Logger(path) as writer:
            for msg in messages:
                writer.on_message_received(msg)
        return
    fd, tmp = tempfile.mkstemp(suffix=fmt.suffix, dir=path.parent)
    os.close(fd)
    try:
        write_messages(messages, Path(tmp))
        with open(tmp, "rb") as src, gzip.open(path, "wb") as dst:
            shutil.copyfileobj(src, dst)
    finally:
        os.unlink(tmp)


def make_car_log(seed: int, out: str | os.PathLike, *, duration_s: float = 120.0,
                 max_speed_m_s: float = 30.0, truth_path: str | os.PathLike | None = None,
                 dbc_paths: Iterable[str | os.PathLike] = (),
                 blemishes: Blemishes = Blemishes(),
                 sensors: SensorModel | None = None) -> LogSummary:
    """Generate the drive for ``seed``, write its CAN log to ``out`` (and its truth).

    Raises
    ------
    ConfigError
        An unknown log suffix, a bad DBC, or a drive parameter out of range.
    """
    out = Path(out)
    sensors = SensorModel() if sensors is None else sensors
    log_format_for(out)  # an unknown suffix fails before the drive is computed
    codec = CanDbcCodec.load(dbc_paths)
    truth = generate_drive(seed, duration_s, max_speed_m_s)
    measurements = car_measurements(truth, seed, sensors)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(_BLEMISH_STREAM + 1)[-1])
    counts = {"dropped": 0, "foreign": 0, "bad_dlc": 0}
    messages = bus_messages(measurements, codec, latency_s=sensors.gnss_latency_s,
                            duration_us=int(truth.t_us[-1]) + 1, blemishes=blemishes,
                            rng=rng, counts=counts)
    write_messages(messages, out)
    if truth_path is not None:
        write_truth_csv(truth, truth_path)
    kinds = [type(m) for m in measurements]
    return LogSummary(out, len(messages), kinds.count(GnssFix), kinds.count(ChassisMotion),
                      kinds.count(WheelSpeeds), **counts)


def _outage(text: str) -> tuple[float, float]:
    start, sep, end = text.partition(":")
    try:
        window = (float(start), float(end))
    except ValueError:
        window = None
    if not sep or window is None or not window[0] < window[1]:
        raise ConfigError(f"a GNSS outage is START:END in seconds, START < END, not {text!r}")
    return window


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="make_car_log", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=nonneg_int, default=1)
    parser.add_argument("--duration", type=positive_float, default=120.0, help="s")
    parser.add_argument("--max-speed", type=positive_float, default=30.0, help="m/s")
    parser.add_argument("--out", type=Path, required=True,
                        help="the CAN log; its suffix picks the format")
    parser.add_argument("--truth", type=Path, help="write the truth CSV here")
    parser.add_argument("--dbc", type=Path, nargs="+", default=[], metavar="FILE",
                        help="DBC files added to the shipped ones")
    parser.add_argument("--drop", type=probability, default=0.0, metavar="P")
    parser.add_argument("--foreign-traffic", action="store_true")
    parser.add_argument("--bad-dlc", type=nonneg_int, default=0, metavar="N")
    parser.add_argument("--gnss-outage", type=str, action="append", default=[],
                        metavar="START:END")
    args = parser.parse_args(argv)
    sensors = SensorModel(gnss_outages_s=tuple(_outage(w) for w in args.gnss_outage))
    summary = make_car_log(args.seed, args.out, duration_s=args.duration,
                           max_speed_m_s=args.max_speed, truth_path=args.truth,
                           dbc_paths=args.dbc, sensors=sensors,
                           blemishes=Blemishes(args.drop, args.foreign_traffic, args.bad_dlc))
    print(summary.line())
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("make_car_log", lambda: main(sys.argv[1:])))
