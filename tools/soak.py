"""Soak both vehicles: long lockstep flights at 100 Hz under random faults, then judge memory,
counters and the telemetry log.

    python -m tools.soak [--minutes 30] [--vehicle nrf24|pixhawk ...] [--seed 0] [--out DIR]
                         [--no-kill]

Each vehicle flies a pilot that keeps it busy (take off, hover, the ellipse track, land, and
take off again after whatever stopped it) for ``--minutes`` of simulated time, while a fault
injector, seeded, strikes every 20 s on average:

* nRF24 (the KTH drone, its emulated radio and serial line, already under bursty loss, bit
  errors and serial garbage throughout): the radio out of range, or the USB cable pulled at
  the laptop, for 0.05-2 s (past 0.5 s the drone's failsafe cuts the motors: re-armed by T);
* Pixhawk (MAVLink in memory): the link silent both ways, or one way, for 0.2-8 s (past 5 s
  of no GCS heartbeat the vehicle's failsafe lands it).

Judged (each a line; the exit status is 1 if one fails): memory with tracemalloc, its peak and
its growth over the last two thirds of the flight (bounded: under ``MAX_GROWTH_KIB``); the
counters (the radio's sent = acked + lost, the link's acked + lost <= sent, every forged frame
counted); the telemetry log read back whole: one ATTITUDE record per answered state, in time
order.  Then, unless ``--no-kill``, each vehicle's ground station is started as a process
(``quadgs fly --headless --log``), killed with SIGKILL in mid-flight, and its log must hold
every record but at most the one being written (:func:`kill_check`).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

#: Memory may grow by this much over the last two thirds of a soak (KiB).
MAX_GROWTH_KIB = 512
#: The longest tlog record: an 8-byte stamp and a MAVLink 2 packet of 280 bytes.
MAX_RECORD_BYTES = 8 + 280
MEAN_FAULT_GAP_S = 20.0
SUPERVISOR_PERIOD_US = 500_000
MEMORY_PERIOD_US = 60_000_000
#: The nRF24 vehicle's air and serial line for the whole soak.
NRF24_BASE_LOSS = "ge:p_good=0.005,p_bad=0.9,good_ms=900,bad_ms=40,ber=1e-5"
NRF24_SERIAL_GARBLE = 1e-4


@dataclass
class SoakReport:
    """What one vehicle's soak measured (see the module docstring)."""

    vehicle: str
    sim_s: float = 0.0
    wall_s: float = 0.0
    faults: dict = field(default_factory=dict)
    keys: dict = field(default_factory=dict)
    peak_kib: float = 0.0
    growth_kib: float = 0.0
    memory_kib: list = field(default_factory=list)
    counters: dict = field(default_factory=dict)
    answered: int = 0
    log_records: int = 0
    log_attitudes: int = 0
    problems: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def line(self) -> str:
        faults = ", ".join(f"{k} {v}" for k, v in sorted(self.faults.items()))
        return (f"soak {self.vehicle}: {self.sim_s / 60:.0f} min simulated in "
                f"{self.wall_s:.0f} s; faults {faults}; keys {self.keys}; memory peak "
                f"{self.peak_kib:,.0f} KiB, growth {self.growth_kib:+,.0f} KiB over the last two "
                f"thirds; {self.answered} states answered, log {self.log_records} records "
                f"({self.log_attitudes} ATTITUDE); counters {self.counters}; "
                f"{'ok' if self.ok else 'PROBLEMS: ' + '; '.join(self.problems)}")


class Gate:
    """A datagram transport that can fall silent in either direction (a MAVLink radio out of
    range): what is sent while closed is gone, what arrives is never read."""

    def __init__(self, inner):
        self.inner = inner
        self.up = self.down = True        # ground -> vehicle, vehicle -> ground

    def send(self, datagram: bytes) -> bool:
        return self.inner.send(datagram) if self.up else True

    def receive(self) -> list[bytes]:
        got = self.inner.receive()
        return got if self.down else []

    def __getattr__(self, name):
        return getattr(self.inner, name)


class Supervisor:
    """Keeps the vehicle flying: T after whatever stopped it, then the track or a landing."""

    def __init__(self, session, rng: np.random.Generator):
        from groundstation.teleop.modes import Mode

        self._session = session
        self._rng = rng
        self._since: tuple[object, int] | None = None
        self._idle = {Mode.DISARMED, Mode.LANDED, Mode.FAILSAFE}
        self._hover = Mode.HOVER
        self.keys: Counter[str] = Counter()

    def __call__(self, now_us: int) -> None:
        mode = self._session.pilot.mode
        if self._since is None or self._since[0] is not mode:
            self._since = (mode, now_us)
        held_s = (now_us - self._since[1]) / 1e6
        key = None
        if mode in self._idle and held_s >= 1.0 and not self._session.link.lost:
            key = "t"
        elif mode is self._hover and held_s >= 5.0:
            key = "r" if self._rng.random() < 0.7 else "l"
        if key is not None:
            self._session.press(key, now_us)
            self.keys[key] += 1
            self._since = None


class FaultInjector:
    """Strikes at random (exponential gaps of :data:`MEAN_FAULT_GAP_S`), seeded."""

    def __init__(self, rng: np.random.Generator, faults: dict, *,
                 mean_gap_s: float = MEAN_FAULT_GAP_S):
        self._rng = rng
        self._mean_gap_s = mean_gap_s
        self._faults = faults             # name -> (start(now_us, duration_us), (lo_s, hi_s))
        self.count: Counter[str] = Counter()
        self._busy_until_us = 0
        self._next_us = self._gap()

    def _gap(self) -> int:
        return int(self._rng.exponential(self._mean_gap_s) * 1e6) + 1

    def __call__(self, now_us: int) -> None:
        if now_us < self._next_us or now_us < self._busy_until_us:
            return
        names = sorted(self._faults)
        name = names[int(self._rng.integers(len(names)))]
        start, (lo_s, hi_s) = self._faults[name]
        duration_us = int(self._rng.uniform(lo_s, hi_s) * 1e6)
        start(now_us, duration_us)
        self.count[name] += 1
        self._busy_until_us = now_us + duration_us
        self._next_us = now_us + duration_us + self._gap()


def _nrf24_faults(flight) -> dict:
    vehicle, sched, cut = flight.opened.vehicle, flight.opened.vehicle.scheduler, flight.opened.cut

    def radio(now_us, duration_us):
        vehicle.air.cut(now_us)
        vehicle.air.restore(now_us + duration_us)

    def cable(now_us, duration_us):
        cut.set(True)
        sched.at(now_us + duration_us, lambda _now: cut.set(False), name="soak-uncut")

    return {"radio out of range": (radio, (0.05, 2.0)), "cable pulled": (cable, (0.05, 2.0))}


def _pixhawk_faults(flight) -> dict:
    link = flight.opened.link
    gate = link.transport = Gate(link.transport)  # the link's transport, behind a gate
    sched = flight.clock.scheduler

    def silence(up: bool, down: bool):
        def start(now_us, duration_us):
            gate.up, gate.down = not up, not down

            def reopen(_now):
                gate.up = gate.down = True

            sched.at(now_us + duration_us, reopen, name="soak-reopen")
        return start

    return {"silent both ways": (silence(True, True), (0.2, 8.0)),
            "silent uplink": (silence(True, False), (0.2, 8.0)),
            "silent downlink": (silence(False, True), (0.2, 8.0))}


VEHICLES = {"nrf24": ("embedded:nrf24", _nrf24_faults), "pixhawk": ("embedded:pixhawk",
                                                                     _pixhawk_faults)}


def soak(vehicle: str, *, minutes: float = 30.0, seed: int = 0,
         out_dir: Path = Path("runs/soak"), mean_fault_gap_s: float = MEAN_FAULT_GAP_S
         ) -> SoakReport:
    """Fly ``vehicle`` (``nrf24`` or ``pixhawk``) for ``minutes`` of simulated time under
    random faults (every ``mean_fault_gap_s`` on average) and judge it (see the module
    docstring)."""
    from groundstation.events import CycleAnswered
    from groundstation.flight import FlightSpec, build_flight
    from groundstation.links.registry import SimVehicle

    url, faults_of = VEHICLES[vehicle]
    rng = np.random.default_rng([seed, len(vehicle)])
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / f"soak-{vehicle}-{seed}.tlog"
    for stale in out_dir.glob(f"{log_path.stem}.*"):
        stale.unlink()
    nrf24 = vehicle == "nrf24"
    sim = SimVehicle(preset="kth" if nrf24 else "borgwarner", seed=seed,
                     loss=NRF24_BASE_LOSS if nrf24 else "none",
                     serial_garble=NRF24_SERIAL_GARBLE if nrf24 else 0.0,
                     estimator="kf")
    report = SoakReport(vehicle)
    tracemalloc.start()
    wall0 = time.perf_counter()
    try:
        flight = build_flight(FlightSpec(url=url, preset=sim.preset, sim=sim,
                                         log_path=log_path, debug_cut=nrf24,
                                         peer_timeout_s=None))
        answered = [0]

        def count(event):
            if isinstance(event, CycleAnswered):
                answered[0] += 1

        flight.session.subscribe(count)
        supervisor = Supervisor(flight.session, rng)
        injector = FaultInjector(rng, faults_of(flight), mean_gap_s=mean_fault_gap_s)
        memory: list[tuple[float, float]] = []
        flight.clock.every(SUPERVISOR_PERIOD_US, supervisor)
        flight.clock.every(SUPERVISOR_PERIOD_US, injector)
        # at least ten samples, so that a short soak's growth is judged too
        memory_period_us = min(MEMORY_PERIOD_US, int(minutes * 6e6))
        flight.clock.every(memory_period_us, lambda now: memory.append(
            (now / 1e6, tracemalloc.get_traced_memory()[0] / 1024)))
        flight.run(limit_s=minutes * 60.0)
        report.sim_s = flight.clock.scheduler.now_us() / 1e6
        report.counters = _check_counters(flight, report.problems)
        flight.close("soak over")
        report.peak_kib = tracemalloc.get_traced_memory()[1] / 1024
    finally:
        tracemalloc.stop()
        report.wall_s = time.perf_counter() - wall0
    report.faults, report.keys = dict(injector.count), dict(supervisor.keys)
    report.answered = answered[0]
    report.memory_kib = [round(kib) for _, kib in memory]
    if len(memory) >= 3:
        third = memory[len(memory) // 3][1]
        report.growth_kib = memory[-1][1] - third
        if report.growth_kib > MAX_GROWTH_KIB:
            report.problems.append(f"memory grew {report.growth_kib:.0f} KiB")
    _check_log(log_path, report)
    return report


def _check_counters(flight, problems: list) -> dict:
    health = flight.session.health().stats()
    out = {"link_sent": health["sent"], "link_acked": health["acked"],
           "link_lost": health["lost"], "link_lost_events": health["link_lost_events"]}
    if health["acked"] is not None and health["lost"] is not None \
            and health["acked"] + health["lost"] > health["sent"]:
        problems.append(f"link acked + lost > sent: {out}")
    vehicle = flight.opened.vehicle
    stats = vehicle.stats() if hasattr(vehicle, "stats") else {}
    radio = stats.get("radio")
    if radio is not None:
        out.update({f"radio_{k}": radio[k] for k in ("sent", "acked", "lost", "crc_errors")})
        if not 0 <= radio["sent"] - radio["acked"] - radio["lost"] <= 1:
            problems.append(f"radio sent != acked + lost: {radio}")
        drone = stats["drone"]
        out.update(failsafe_events=drone["failsafe_events"], pwm_valid=drone["pwm_valid"],
                   pwm_rejected=sum(drone["pwm_rejected"].values()))
        if health["crc_errors"] != health["drops"].get("crc", 0):
            problems.append("the link's CRC errors are not its CRC drops")
    return out


def _check_log(path: Path, report: SoakReport) -> None:
    from groundstation.telemetry.tlog import read_tlog

    records = read_tlog(path)
    report.log_records = len(records)
    stamps = [t for t, _ in records]
    report.log_attitudes = sum(m.get_type() == "ATTITUDE" for _, m in records)
    if report.log_attitudes != report.answered:
        report.problems.append(f"log has {report.log_attitudes} ATTITUDE records for "
                               f"{report.answered} answered states")
    if any(b < a for a, b in zip(stamps, stamps[1:], strict=False)):
        report.problems.append("log timestamps go back")
    torn = path.stat().st_size - _whole_records_bytes(path.read_bytes())
    if torn:
        report.problems.append(f"log ends in {torn} torn bytes after a clean close")


def _whole_records_bytes(data: bytes) -> int:
    """How many leading bytes of a tlog are whole records (stamp + MAVLink packet)."""
    from groundstation.telemetry.tlog import _packet_length

    pos = 0
    while pos + 8 < len(data):
        length = _packet_length(data, pos + 8)
        if length is None or pos + 8 + length > len(data):
            break
        pos += 8 + length
    return pos


def kill_check(vehicle: str, out_dir: Path, *, min_bytes: int = 200_000,
               timeout_s: float = 120.0) -> dict:
    """Start ``quadgs fly --headless`` on ``vehicle`` with a log, SIGKILL it once the log holds
    ``min_bytes``, and measure what the log lost: bytes past its last whole record (at most
    one record's worth may be torn)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    log = out_dir / f"kill-{vehicle}.tlog"
    for stale in out_dir.glob(f"{log.stem}.*"):
        stale.unlink()
    argv = [sys.executable, "-m", "groundstation.cli.main", "fly", "--headless", "--link",
            vehicle, "--keys", "t,wait:3000", "--log", str(log)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + timeout_s
    try:
        while (not log.exists() or log.stat().st_size < min_bytes) and proc.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.02)
        alive = proc.poll() is None
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    data = log.read_bytes() if log.exists() else b""
    whole = _whole_records_bytes(data)
    from groundstation.telemetry.tlog import read_tlog

    return {"vehicle": vehicle, "killed_in_flight": alive, "bytes": len(data),
            "records": len(read_tlog(log)) if data else 0, "torn_bytes": len(data) - whole,
            "ok": alive and len(data) >= min_bytes and len(data) - whole < MAX_RECORD_BYTES}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="soak", description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=30.0)
    p.add_argument("--vehicle", action="append", choices=sorted(VEHICLES), default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/soak"))
    p.add_argument("--no-kill", action="store_true")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    results, ok = [], True
    for name in args.vehicle or sorted(VEHICLES):
        report = soak(name, minutes=args.minutes, seed=args.seed, out_dir=args.out)
        print(report.line(), flush=True)
        ok &= report.ok
        results.append({**asdict(report), "ok": report.ok})
        if not args.no_kill:
            killed = kill_check(name, args.out)
            print(f"kill {name}: {killed}", flush=True)
            ok &= killed["ok"]
            results.append(killed)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
