"""Seeded flights give the very bytes and figures they gave when these digests were pinned.

The guard of every speed-up: a faster kernel, fewer scheduler events or a leaner filter may
change how the work is done, never what crosses a link or what a flight reports.  Each flight
below is tapped where a real ground station would sit (the laptop's serial port or MAVLink
socket, or the ideal link's byte handover) and at the drone's ESC outputs; every non-empty read
and every write is hashed with its simulated microsecond, and so is the flight's result JSON
(less its wall-clock figures).  The digests were taken on the code before any speed work;
the flights cover each link kind (ideal, the emulated nRF24 stack on the true state and on the
drone's Kalman filters, both wire formats, loss with bit errors, garbled serial bytes, a cut
link, MAVLink to the Pixhawk-class vehicle) and a mission trial on each link.

If a change breaks one of these on purpose (a fix that changes behaviour), say so in its
commit and pin the new digests there; a speed-up never does.
"""

from __future__ import annotations

import hashlib
import json
import math

import pytest

from groundstation.flight import FlightSpec, build_flight
from groundstation.links.registry import SimVehicle
from groundstation.missions import prepare_batch
from groundstation.missions.montecarlo import run_batch
from groundstation.missions.results import without_timing
from groundstation.sim import runner
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset

GE_LOSS_BER = "ge:p_good=0.02,p_bad=0.9,good_ms=300,bad_ms=40,ber=2e-4"

#: flight name -> (wire digest, figures digest): the first 16 hex digits of each SHA-256.
#: The figures of the nRF24 flights were pinned again, wire digests untouched, when their result
#: gained one field (``pwm_auth``: whether the motor commands were authenticated), and every
#: figures digest again, wire digests untouched, when the figures were first hashed rounded to
#: :data:`FIGURE_DIGITS` (their unrounded last bits differ between AVX-512 and AVX2 machines).
PINNED = {
    "sim-ideal-hover": ('723ea093c1cb965e', '8240921a80d0ca7d'),
    "sim-ideal-step-ascii": ('05a7fc1fe8b62bb1', 'd632af94352047dc'),
    "sim-nrf24-truth-hover": ('c5328bad00f46bdf', 'f7fae4d2ae2faeb4'),
    "sim-nrf24-kf-hover": ('1756e3c963698229', 'd783acd41303c6fa'),
    "sim-nrf24-kthkf-ascii-250k": ('429a4db251cb1732', '5c4c8c493a97ebf3'),
    "sim-nrf24-loss-ber-garble": ('ac585d8920b767d5', 'a25eb59196e2dff9'),
    "sim-nrf24-cut-link": ('fc7276c5d11962e5', 'c2596af52670abe0'),
    "fly-nrf24-kf-keys": ('2dd05ece73241a43', '7e39e16624f6a00a'),
    "fly-ideal-keys": ('3e9ebe917a774884', '70eed0d685ba0cee'),
    "fly-pixhawk-keys": ('f139cca649c4db2f', 'bfddf4fa88bae28a'),
    "race-ideal": ('9fcd2745969f4f07', '76f7a08389afa108'),
    "race-nrf24": ('29d4fd90a5f111d7', 'a65ce5dbb503944c'),
}


class WireTap:
    """A running SHA-256 of ``(what, simulated µs, bytes)`` records."""

    def __init__(self, now_us):
        self._now_us = now_us
        self._hash = hashlib.sha256()
        self.records = 0

    def add(self, what: str, data: bytes) -> None:
        data = bytes(data)
        self._hash.update(f"{what} {self._now_us()} {len(data)} ".encode() + data + b"\n")
        self.records += 1

    def digest(self) -> str:
        return self._hash.hexdigest()[:16]


class _TransportTap:
    """A byte or datagram transport that tells the tap what went through it."""

    def __init__(self, inner, tap: WireTap):
        self._inner = inner
        self._tap = tap

    def read_available(self) -> bytes:
        data = self._inner.read_available()
        if data:
            self._tap.add("rx", data)
        return data

    def write(self, data: bytes) -> int:
        n = self._inner.write(data)
        self._tap.add(f"tx{n}", data)
        return n

    def receive(self) -> list[bytes]:
        datagrams = self._inner.receive()
        for d in datagrams:
            self._tap.add("rx", d)
        return datagrams

    def send(self, datagram: bytes) -> bool:
        ok = self._inner.send(datagram)
        self._tap.add(f"tx{int(bool(ok))}", datagram)
        return ok

    def __getattr__(self, name):
        return getattr(self._inner, name)


def tap_flight(link, vehicle, now_us) -> WireTap:
    """Tap ``link`` where the ground station meets it, and the drone's ESCs."""
    tap = WireTap(now_us)
    if hasattr(link, "transport"):              # serial and MAVLink links
        link.transport = _TransportTap(link.transport, tap)
    else:                                        # the ideal link hands bytes over directly
        deliver, send = link.deliver, link.send

        def tapped_deliver(l_pkt, q_pkt, t_us):
            tap.add("state", l_pkt + q_pkt)
            return deliver(l_pkt, q_pkt, t_us)

        def tapped_send(command, t_us):
            ok = send(command, t_us)
            tap.add("pwm", repr((command.seq, command.pwm_us, command.command)).encode())
            return ok

        link.deliver, link.send = tapped_deliver, tapped_send
    drone = getattr(vehicle, "drone", None)
    if drone is not None:
        esc = drone.esc_output

        def tapped_esc(pwm_us):
            tap.add("esc", repr(tuple(int(p) for p in pwm_us)).encode())
            return esc(pwm_us)

        drone.esc_output = tapped_esc
    return tap


#: Significant digits of every float a figures digest hashes.  The figures are reductions over
#: the flight (means, RMS, maxima) that numpy computes with the widest SIMD the CPU has, so an
#: AVX-512 and an AVX2 machine round them differently in the last bit or two; ten digits are
#: far above that and far below any change of the flight itself (whose wire bytes, hashed
#: exactly, would change first).
FIGURE_DIGITS = 10


def _rounded(value):
    """``value`` with every float (at any depth) rounded to :data:`FIGURE_DIGITS` significant
    digits; NaN and infinities kept."""
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.{FIGURE_DIGITS}g}")
    return value


def figures_digest(result) -> str:
    text = json.dumps(_rounded(result), sort_keys=True, allow_nan=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _sim(monkeypatch, **options) -> tuple[str, str]:
    taps = []

    class TappedRun(runner.ScenarioRun):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            taps.append(tap_flight(self.session.link, self.vehicle,
                                   self.flight.clock.scheduler.now_us))

    monkeypatch.setattr(runner, "ScenarioRun", TappedRun)
    result = runner.run_scenario(load_preset("kth"), runner.SimOptions(**options))
    result.pop("sim_rtf")
    assert taps[0].records > 100
    return taps[0].digest(), figures_digest(result)


def _fly(url: str, keys: str, *, preset: str = "kth", **sim) -> tuple[str, str]:
    flight = build_flight(FlightSpec(url=url, preset=preset, sim=SimVehicle(**sim),
                                     script=parse_key_script(keys)))
    tap = tap_flight(flight.session.link, flight.opened.vehicle, flight.clock.now_us)
    try:
        flight.run(limit_s=40.0)
    finally:
        flight.close()
    result = flight.result()
    result.pop("sim_rtf", None)
    assert tap.records > 100
    return tap.digest(), figures_digest(result)


def _race(monkeypatch, link: str) -> tuple[str, str]:
    from groundstation.sim import mission_rig

    taps = []

    class TappedRig(mission_rig.MissionRig):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            taps.append(tap_flight(self.session.link, self.vehicle, self.now_us))

    monkeypatch.setattr(mission_rig, "MissionRig", TappedRig)
    batch = prepare_batch("race", course="ae353-seven-gates", trials=1, seed=3, link=link)
    results = run_batch(batch.specs)
    assert results[0]["finished"]
    return taps[0].digest(), figures_digest(without_timing(results))


FLIGHTS = {
    "sim-ideal-hover": lambda mp: _sim(mp, scenario="hover", duration_s=3.0, seed=0),
    "sim-ideal-step-ascii": lambda mp: _sim(mp, scenario="step", duration_s=3.0, seed=0,
                                            step_axis="z", fmt="ascii"),
    "sim-nrf24-truth-hover": lambda mp: _sim(mp, scenario="hover", duration_s=3.0, seed=1,
                                             link="nrf24"),
    "sim-nrf24-kf-hover": lambda mp: _sim(mp, scenario="hover", duration_s=3.0, seed=2,
                                          link="nrf24", estimator="kf"),
    "sim-nrf24-kthkf-ascii-250k": lambda mp: _sim(mp, scenario="ellipse", duration_s=2.0,
                                                  seed=5, link="nrf24", estimator="kth-kf",
                                                  fmt="ascii", data_rate="250k"),
    "sim-nrf24-loss-ber-garble": lambda mp: _sim(mp, scenario="hover", duration_s=3.0, seed=3,
                                                 link="nrf24", loss=GE_LOSS_BER,
                                                 serial_garble=0.005),
    "sim-nrf24-cut-link": lambda mp: _sim(mp, scenario="hover", duration_s=2.5, seed=6,
                                          link="nrf24", estimator="kf", cut_link_at_s=1.2),
    "fly-nrf24-kf-keys": lambda mp: _fly("embedded:nrf24", "t,space*2,w,h,l", seed=4),
    "fly-ideal-keys": lambda mp: _fly("embedded:ideal", "t,space,d,h,l", seed=4,
                                      estimator="truth"),
    "fly-pixhawk-keys": lambda mp: _fly("embedded:pixhawk", "t,wait:2,w*2,h,l",
                                        preset="borgwarner", seed=4, estimator="truth"),
    "race-ideal": lambda mp: _race(mp, "ideal"),
    "race-nrf24": lambda mp: _race(mp, "nrf24"),
}


@pytest.mark.parametrize("name", sorted(FLIGHTS))
def test_a_seeded_flight_gives_the_pinned_bytes_and_figures(name, monkeypatch):
    assert FLIGHTS[name](monkeypatch) == PINNED[name]
