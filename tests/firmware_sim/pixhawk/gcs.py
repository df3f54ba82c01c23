"""A lockstep ground station for the Pixhawk tests: our codec on the vehicle's datagram link."""

from __future__ import annotations

import math

import numpy as np

from firmware_sim.pixhawk import EstimateNoise, PixhawkVehicle
from firmware_sim.scheduler import Scheduler
from protocol.mavlink import MavlinkCodec, mavlink_messages
from protocol.preset import load_preset

M = mavlink_messages()
BORGWARNER = load_preset("borgwarner")
#: type_mask bits (set: ignored): velocity only, position only; yaw given, yaw rate ignored
VELOCITY_ONLY = 0b1001_1100_0111
POSITION_ONLY = 0b1001_1111_1000


class Gcs:
    """Sends as system 255, component 190; records every message with its arrival time."""

    def __init__(self, vehicle: PixhawkVehicle, *, signing=None, heartbeat_s: float | None = 1.0,
                 system_id: int = 255, component_id: int = 190, beside: Gcs | None = None):
        self.vehicle = vehicle
        self.sched: Scheduler = vehicle.scheduler
        self.codec = MavlinkCodec(system_id, component_id, signing=signing)
        if beside is None:
            self.received: list[tuple[int, object]] = []
            vehicle.host.add_listener(self._on_arrival)
        else:                          # a second sender on the same link: shares what arrives
            self.received = beside.received
        self._heartbeat = None
        if heartbeat_s is not None:
            self._heartbeat = self.sched.every(round(heartbeat_s * 1e6), self._beat,
                                               name="gcs-heartbeat")

    def _beat(self, _now_us: int) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                              M.MAV_STATE_ACTIVE, 3))

    def stop_heartbeats(self) -> None:
        if self._heartbeat is not None:
            self._heartbeat.cancel()
            self._heartbeat = None

    def unix_us(self) -> int:
        return self.vehicle.mavlink.epoch_unix_us + self.sched.now_us()

    def _on_arrival(self) -> None:
        for datagram in self.vehicle.host.receive():
            self.codec.feed_datagram(datagram, now_unix_us=self.unix_us())
        while (msg := self.codec.next_message()) is not None:
            self.received.append((self.sched.now_us(), msg))

    def send(self, message) -> None:
        self.vehicle.host.send(self.codec.encode(message, now_unix_us=self.unix_us()))

    def run(self, seconds: float) -> None:
        self.sched.run_for(round(seconds * 1e6))

    def of(self, kind: str, since_us: int = 0, component: int | None = None) -> list:
        return [m for t, m in self.received if m.get_type() == kind and t >= since_us
                and (component is None or m.get_srcComponent() == component)]

    def command(self, command: int, *params: float, component: int = 1, settle_s: float = 0.05):
        """Send a COMMAND_LONG and return its COMMAND_ACK (None if none came)."""
        p = list(params) + [0.0] * (7 - len(params))
        start = self.sched.now_us()
        self.send(M.MAVLink_command_long_message(1, component, command, 0, *p))
        self.run(settle_s)
        acks = [m for m in self.of("COMMAND_ACK", start) if m.command == command
                and m.target_system == self.codec.system_id]
        return acks[-1] if acks else None

    def command_int(self, command: int, frame: int, params4, x: int, y: int, z: float,
                    component: int = 1):
        start = self.sched.now_us()
        self.send(M.MAVLink_command_int_message(1, component, frame, command, 0, 0, *params4,
                                                x, y, z))
        self.run(0.05)
        acks = [m for m in self.of("COMMAND_ACK", start) if m.command == command]
        return acks[-1] if acks else None

    def setpoint(self, *, frame=M.MAV_FRAME_LOCAL_NED, mask=VELOCITY_ONLY, pos=(0, 0, 0),
                 vel=(0, 0, 0), yaw=0.0, yaw_rate=0.0) -> None:
        self.send(M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, frame, mask, *pos, *vel, 0, 0, 0, yaw, yaw_rate))

    def armed(self) -> bool:
        beats = self.of("HEARTBEAT", component=1)
        return bool(beats and beats[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def hovering_vehicle(alt_m: float = 5.0, *, seed: int = 0, noise=None, **kw) -> PixhawkVehicle:
    """In the air at ``alt_m`` above home, armed, in GUIDED, the estimate equal to the truth."""
    state = np.zeros(12)
    state[11] = -alt_m
    return PixhawkVehicle(Scheduler(), BORGWARNER, seed=seed, state12=state, airborne=True,
                          noise=EstimateNoise.none() if noise is None else noise, **kw)


def step_metrics(t_s, y, start: float, target: float) -> dict:
    """Rise time 10-90 %, overshoot (%), 5 % settling time and final value (as a fraction)."""
    t_s, y = np.asarray(t_s), (np.asarray(y) - start) / (target - start)
    t10 = t_s[np.argmax(y >= 0.1)]
    t90 = t_s[np.argmax(y >= 0.9)]
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.05)
    return {"rise_s": float(t90 - t10), "t90_s": float(t90),
            "overshoot_pct": float(max(0.0, y.max() - 1.0) * 100),
            "settle_s": float(t_s[outside[-1]]) if outside.size else 0.0,
            "final": float(y[-1]), "reached": bool(y.max() >= 0.9)}


def deg(x: float) -> float:
    return math.degrees(x)
