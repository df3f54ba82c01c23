"""Lockstep flights of the embedded nRF24 vehicle for the reliability tests: a scenario flown
through every byte of the emulated link, with hooks to disturb it and the figures to judge it."""

from __future__ import annotations

import secrets
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groundstation.sim.runner import ScenarioRun, SimOptions
from groundstation.sim.scenarios import build_scenario
from protocol.preset import load_preset


def write_key(path: Path) -> Path:
    """A fresh PWM key file, readable by its owner only."""
    path.write_text(secrets.token_hex(32) + "\n")
    path.chmod(0o600)
    return path


@dataclass
class Flown:
    """A flown scenario: time, true position error from the reference, and the counters."""

    run: ScenarioRun
    t_s: np.ndarray
    err_m: np.ndarray
    esc_log: list[tuple[int, ...]] = field(default_factory=list)

    @property
    def drone(self):
        return self.run.vehicle.drone

    @property
    def result(self) -> dict:
        return self.run.link_result()

    def max_err_after(self, t_s: float) -> float:
        return float(self.err_m[self.t_s >= t_s].max())


def build(scenario: str = "hover", *, duration_s: float = 10.0, **options) -> ScenarioRun:
    """A scenario flight over the emulated nRF24 link, ready to disturb and run."""
    params = load_preset("kth")
    opts = SimOptions(scenario, link="nrf24", duration_s=duration_s, **options)
    sc = build_scenario(scenario, params, duration_s=opts.duration_s)
    return ScenarioRun(params, sc, opts)


def fly(run: ScenarioRun, *, log_escs: bool = False) -> Flown:
    """Run ``run`` to its end; with ``log_escs`` every pulse set the drone drives is kept."""
    esc_log: list[tuple[int, ...]] = []
    if log_escs:
        drone = run.vehicle.drone
        drive = drone.esc_output

        def logged(pwm_us):
            esc_log.append(tuple(pwm_us))
            return drive(pwm_us)

        drone.esc_output = logged
    rec = run.run().arrays()
    err = np.linalg.norm(rec["pos"] - rec["ref"], axis=1)
    return Flown(run, rec["t_s"], err, esc_log)


def check_radio_counters(result: dict) -> None:
    """The drone's radio: every write ended acked or lost (sent = acked + lost), but for the
    one still on air when the run stopped."""
    radio = result["radio"]
    assert 0 <= radio["sent"] - (radio["acked"] + radio["lost"]) <= 1, radio


@dataclass
class Scripted:
    """A key-script flight of the embedded nRF24 drone in lockstep, with the session's events
    and the true altitude every 50 ms."""

    flight: object
    events: list = field(default_factory=list)
    alt_m: list[tuple[float, float]] = field(default_factory=list)

    @property
    def vehicle(self):
        return self.flight.opened.vehicle

    def run(self, limit_s: float) -> dict:
        self.flight.run(limit_s=limit_s)
        self.flight.close("end")
        return self.flight.result()

    def first(self, kind, after_s: float = 0.0):
        """The first event of type ``kind`` at or after ``after_s``, or None."""
        return next((e for e in self.events if isinstance(e, kind) and e.t_us >= after_s * 1e6),
                    None)

    def alt_at(self, t_s: float) -> float:
        return min(self.alt_m, key=lambda ta: abs(ta[0] - t_s))[1]


def scripted(keys: str, *, key_interval_s: float = 1.0, pwm_key: Path | None = None,
             url: str = "embedded:nrf24", debug_cut: bool = False, **sim) -> Scripted:
    """A key-script flight (``quadgs fly --headless --keys``) ready to disturb and run."""
    from groundstation.flight import FlightSpec, build_flight
    from groundstation.links.registry import SimVehicle
    from groundstation.teleop.script import parse_key_script

    spec = FlightSpec(url=url, preset=sim.get("preset", "kth"), sim=SimVehicle(**sim),
                      script=parse_key_script(keys, key_interval_s), pwm_key=pwm_key,
                      peer_timeout_s=None, debug_cut=debug_cut)
    flight = build_flight(spec)
    out = Scripted(flight)
    flight.session.subscribe(out.events.append)
    plant = flight.opened.vehicle.plant
    flight.clock.every(50_000, lambda now_us: out.alt_m.append((now_us / 1e6,
                                                                 -float(plant.x[11]))))
    return out


class Plug:
    """The laptop's end of the serial line as one ground-station process holds it: pulled
    (:meth:`close`, the process died) it reads and writes nothing, and whatever the ground MCU
    sends waits for the next process to open the port."""

    def __init__(self, inner):
        self.inner = inner
        self.pulled = False

    def write(self, data: bytes) -> int:
        return len(data) if self.pulled else self.inner.write(data)

    def read_available(self) -> bytes:
        return b"" if self.pulled else self.inner.read_available()

    def close(self) -> None:
        self.pulled = True


#: What ``rig:NAME`` links open: a vehicle shared by the ground stations that open it in turn,
#: and how each one signs (``signer(request)``).
BENCHES: dict[str, dict] = {}


def open_rig(target: str, request):
    """The registry's opener for ``rig:NAME``: a serial link on :data:`BENCHES`'s vehicle
    (built by the first ground station to open it), through a :class:`Plug` of its own."""
    from firmware_sim.scheduler import Scheduler
    from groundstation.control.predictor import ack_payload_delay_s
    from groundstation.links.registry import OpenedLink, SimVehicle
    from groundstation.links.serial_link import SerialLink
    from groundstation.sim.embedded_link import LockstepClock, build_vehicle
    from protocol.pwm_key import read_pwm_key
    from protocol.wire_format import WireFormat

    bench = BENCHES[target]
    fmt, params = WireFormat.BINARY, request.params
    vehicle = bench.get("vehicle")
    if vehicle is None:
        key = None if request.pwm_key is None else read_pwm_key(request.pwm_key)
        vehicle = bench["vehicle"] = build_vehicle(Scheduler(), params, fmt,
                                                   request.sim or SimVehicle(), auth_key=key)
    else:
        vehicle.host.read_available()  # sent while no ground station had the port open: gone
    link = SerialLink(Plug(vehicle.host), fmt=fmt, signer=bench["signer"](request),
                      expected_rate_hz=float(params.rates.mcu_hz))
    return OpenedLink(link, f"rig {target}", LockstepClock(vehicle.scheduler,
                                                           vehicle.host.arrival),
                      command_delay_cycles=1,
                      predictor_delay_s=ack_payload_delay_s(params, fmt, "1M"), vehicle=vehicle)


def register_rig() -> None:
    from groundstation.links import registry

    if "rig" not in {k.name for k in registry.kinds()}:
        registry.register(registry.LinkKind("rig", ("rig",), "tests.reliability.rig:open_rig",
                                            "a test bench's vehicle, one ground station at "
                                            "a time"))
