"""A follow flight: the car's CAN data replayed (or live) → car-state filter → follow reference
→ MAVLink set-points and gimbal aims, with its figures, track CSV and plots.

:class:`FollowSpec` says what to follow and with which vehicle; :meth:`FollowSpec.build` gives a
:class:`FollowRun`, which is a flight (:func:`~groundstation.flight.build_flight` with a
:class:`~.pilot.FollowPilot`) plus a 100 Hz task on the flight's clock: it takes the car's
measurements due, feeds the filter, presses the pilot's keys when ``auto`` (T once the vehicle
answers, R once it hovers and the car is known, Esc once the drive is over: land, then end) and
records a row of the track.  Lockstep (``--speed max``, the embedded Pixhawk) and real time (a
vehicle on MAVLink) run the very same code.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..can.source import open_car_source
from ..events import CarSeen, VehicleOrigin
from ..flight import FlightSpec, build_flight
from ..links.mavlink_health import MavlinkLinkHealth
from ..teleop.modes import Mode
from .follower import CarFollower
from .geodesy import NedToGeodetic
from .measurements import GnssFix
from .metrics import FollowMetrics
from .pilot import FollowPilot
from .shortest_path import FollowConfig
from .truth import CarTruth

#: The follow task's period, µs (the car's chassis rate).
STEP_US = 10_000
#: How often the screen is told where the car is, µs.
CAR_EVENT_US = 200_000
TRACK_COLUMNS = ("t_s", "car_lat_deg", "car_lon_deg", "drone_lat_deg", "drone_lon_deg",
                 "drone_alt_m", "gimbal_pitch_deg", "gimbal_yaw_deg", "follow_dist_m")


@dataclass(frozen=True)
class FollowSpec:
    """A follow flight.

    Attributes
    ----------
    flight : FlightSpec
        The vehicle (``embedded:pixhawk`` in lockstep, or a MAVLink URL).
    can_log : Path or None
        A CAN log (any python-can format); or ``can_bus``: a live bus
        (``interface:channel[@bitrate]``).
    dbc : tuple of Path
        DBC files added to the shipped ones.
    speed : float
        Replay speed (1: the log's timing); lockstep runs as fast as the CPU allows anyway.
    filter_name : str
        ``cf`` (the Linköping complementary filter) or ``ekf``.
    truth : Path or None
        The car's true track (a generated drive's truth CSV), for the error figures.
    auto : bool
        Press the keys by itself (see the module docstring).
    track_csv : Path or None
    follow : FollowConfig
    """

    flight: FlightSpec
    can_log: Path | None = None
    can_bus: str | None = None
    dbc: tuple[Path, ...] = ()
    speed: float = 1.0
    filter_name: str = "cf"
    truth: Path | None = None
    auto: bool = True
    track_csv: Path | None = None
    follow: FollowConfig = field(default_factory=FollowConfig)

    def build(self) -> FollowRun:
        return FollowRun(self)


class FollowRun:
    """A built follow flight (see the module docstring); it has a flight's interface."""

    def __init__(self, spec: FollowSpec):
        self.spec = spec
        self.truth = CarTruth.read(spec.truth) if spec.truth is not None else None
        self.source = None
        self._track = None
        self.follower = CarFollower(spec.filter_name, spec.follow)
        self.pilot = FollowPilot(self.follower)
        self.flight = build_flight(spec.flight, pilot=self.pilot)
        try:
            self.source = open_car_source(spec.can_log if spec.can_log is not None
                                          else _bus(spec.can_bus),
                                          dbc_paths=list(spec.dbc) or None, speed=spec.speed)
            self._track = _open_track(spec.track_csv)
        except BaseException:
            self.close("refused")
            raise
        self.metrics = FollowMetrics(spec.follow.standoff_m, spec.speed)
        self._to_geo: NedToGeodetic | None = None
        self._stage = 0
        self._car_due_us = 0
        self.session.subscribe(self._on_event)
        self.flight.clock.every(STEP_US, self._step)

    # ------------------------------------------------------------------ a flight's interface

    @property
    def session(self):
        return self.flight.session

    @property
    def opened(self):
        return self.flight.opened

    @property
    def clock(self):
        return self.flight.clock

    def run(self, *, limit_s: float | None = None, service=None, wake_fds=()) -> None:
        self.flight.run(limit_s=limit_s, service=service, wake_fds=wake_fds)

    def close(self, reason: str = "stopped") -> None:
        try:
            self.flight.close(reason)
        finally:
            if self.source is not None:
                self.source.close()
            if self._track is not None:
                self._track[0].close()

    def result(self) -> dict:
        out = self.flight.result()
        out["mission"] = "follow"
        out.update(self.metrics.figures(self.truth, self.follower.origin))
        stats = self.source.stats.as_dict()
        out.update({k: stats[k] for k in ("frames_read", "frames_decoded", "frames_rejected")})
        out["can"] = stats
        out["can_error"] = self.source.error
        out["filter"] = self.spec.filter_name
        out["car_filter_stats"] = (None if self.follower.filter is None
                                   else dict(self.follower.filter.stats))
        return out

    # ------------------------------------------------------------------ the 100 Hz task

    def _on_event(self, event) -> None:
        if isinstance(event, VehicleOrigin):
            self.follower.set_origin(event.lat_deg, event.lon_deg, event.alt_m)
            self._to_geo = NedToGeodetic(self.follower.origin)

    def _step(self, now_us: int) -> None:
        measurements = self.source.poll(now_us)
        self.follower.feed(measurements)
        for m in measurements:
            if isinstance(m, GnssFix) and m.usable:
                self.metrics.fix(m)
        if self.spec.auto:
            self._press_keys(now_us)
        sample = self.session.last_sample
        car = None if self.follower.filter is None else self.follower.filter.estimate(now_us)
        if sample is None or car is None or self._to_geo is None or self.source.done:
            return  # after the drive the estimate only dead-reckons: nothing to judge
        health = self.session.health(now_us)
        gimbal = ((health.gimbal_pitch_deg, health.gimbal_yaw_deg)
                  if isinstance(health, MavlinkLinkHealth) else (None, None))
        tracking = self.pilot.mode is Mode.TRACK
        drone = (sample.x_m, sample.y_m, sample.z_m)
        row = self.metrics.step(now_us, car, drone, sample.yaw_rad, gimbal, tracking,
                                self.follower.pointer.rate_limited)
        if now_us >= self._car_due_us:  # the screen's view of the car, 5 Hz
            self._car_due_us = now_us + CAR_EVENT_US
            self.session.publish(CarSeen(now_us, car.north_m, car.east_m, car.speed_m_s,
                                         row["follow_dist_m"]))
        if self._track is not None:
            self._write_row(now_us, car, drone, row)

    def _press_keys(self, now_us: int) -> None:
        mode, session = self.pilot.mode, self.session
        if self._stage == 0 and mode is Mode.DISARMED and session.link.peer_seen \
                and session.last_sample is not None:
            self._stage = 1
            session.press("t", now_us)
        elif self._stage == 1 and mode is Mode.HOVER and self.follower.estimate is not None:
            self._stage = 2
            session.press("r", now_us)
        elif self._stage == 2 and self.source.done and mode is Mode.TRACK:
            self._stage = 3
            session.note("the drive is over: landing", now_us, source="key")
            session.press("esc", now_us)

    def _write_row(self, now_us: int, car, drone, row: dict) -> None:
        fh, writer = self._track
        car_lat, car_lon = self._to_geo(car.north_m, car.east_m)
        lat, lon = self._to_geo(drone[0], drone[1])
        writer.writerow([f"{now_us / 1e6:.2f}", f"{car_lat:.8f}", f"{car_lon:.8f}",
                         f"{lat:.8f}", f"{lon:.8f}",
                         f"{self.follower.origin.alt_m - drone[2]:.2f}",
                         _num(row.get("gimbal_pitch_deg")), _num(row.get("gimbal_yaw_deg")),
                         _num(row.get("follow_dist_m"))])


def _num(value) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.2f}"


def _open_track(path: Path | None):
    if path is None:
        return None
    from protocol.errors import ConfigError

    try:
        fh = open(path, "w", newline="", encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write the track ({exc.strerror})", source=str(path)) from None
    writer = csv.writer(fh)
    writer.writerow(TRACK_COLUMNS)
    return fh, writer


def _bus(text: str | None):
    from ..can.bus import BusSpec

    return BusSpec.parse(text)
