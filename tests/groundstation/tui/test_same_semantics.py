"""``quadgs fly --headless --keys`` and the TUI share exactly the same key semantics.

The same presses at the same (simulated) times, once as a headless key script and once through
the app's keys, give the same mode timeline, refusals and flight.
"""

import asyncio

import pytest

from groundstation.flight import FlightSpec, build_flight
from groundstation.links.registry import SimVehicle
from groundstation.teleop.script import parse_key_script
from groundstation.tui.app import GroundStationApp
from tests.groundstation.tui.sim_backend import SimBackend

# the last wait outlasts the landing: a headless script that ends in the air is landed by the
# session with an Esc of its own, which is no key of the pilot's
KEYS = "t,wait:3,space,w,w,l,h,e,d,h,l,wait:10"
TEXTUAL = {"space": "space", "esc": "escape"}


def headless():
    script = parse_key_script(KEYS, 1.0)
    flight = build_flight(FlightSpec(url="embedded:nrf24", script=script,
                                     sim=SimVehicle(estimator="truth")))  # as SimBackend
    flight.run(limit_s=40.0)
    return flight.session, flight.opened.vehicle, script


def interactive(script):
    backend = SimBackend()
    app = GroundStationApp(backend, refresh_hz=None)

    async def main():
        async with app.run_test(size=(120, 36)) as pilot:
            backend.advance_until(lambda b: b.session.autopilot.last_sample is not None, 2.0)
            t0 = backend.now_us()
            for at_us, key in script.presses:
                backend.advance((t0 + at_us - backend.now_us()) / 1e6)
                await pilot.press(TEXTUAL.get(key, key))
            backend.advance_until(lambda b: b.session.pilot.settled, 20.0)
            app.refresh_panels()

    asyncio.run(main())
    return backend


def test_script_and_keyboard_fly_the_same_flight():
    session, vehicle, script = headless()
    backend = interactive(script)

    def story(s):
        return [(m.value, cause) for _, m, cause in s.pilot.timeline]

    assert story(backend.session) == story(session)
    assert ["refused" if r.status == "refused" else r.key for r in backend.presses] == \
        ["refused" if r.status == "refused" else r.key for _, r in session.keys]
    assert session.pilot.mode.value == backend.session.pilot.mode.value == "LANDED"
    for ours, theirs in zip(backend.plant.x[9:12], vehicle.plant.x[9:12], strict=True):
        assert float(ours) == pytest.approx(float(theirs), abs=0.05)
