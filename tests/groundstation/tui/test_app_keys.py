"""The TUI driven by key presses (textual's Pilot) over the embedded vehicle on the sim clock.

Each test presses keys as a pilot would, advances simulated time, redraws, and checks the mode
machine, the reference, what the screen says, and the simulated drone's true state.
"""

import asyncio

import pytest

from groundstation.teleop.modes import Mode
from groundstation.tui.app import GroundStationApp
from tests.groundstation.tui.sim_backend import SimBackend

SIZE = (120, 36)


def text_of(app, selector: str) -> str:
    return str(app.query_one(selector).content)


def fly(scenario, **backend_kw):
    """Run ``scenario(app, pilot, backend)`` inside ``run_test``; returns the backend."""
    backend = SimBackend(**backend_kw)
    app = GroundStationApp(backend, vehicle_label="sim", refresh_hz=None)

    async def main():
        async with app.run_test(size=SIZE) as pilot:
            backend.advance(0.3)
            app.refresh_panels()
            await scenario(app, pilot, backend)

    asyncio.run(main())
    return backend, app


async def step(app, pilot, backend, seconds):
    backend.advance(seconds)
    app.refresh_panels()
    await pilot.pause()
    return app.last_snapshot


async def take_off(app, pilot, backend):
    await pilot.press("t")
    backend.advance_until(lambda b: b.session.pilot.mode is Mode.HOVER, 6.0)
    return await step(app, pilot, backend, 1.0)


def test_take_off_climb_fly_forward_hover_land_and_quit():
    seen = {}

    async def scenario(app, pilot, b):
        assert "link up" in text_of(app, "#link")
        snap = await take_off(app, pilot, b)
        assert snap.mode is Mode.HOVER and snap.sample.armed
        assert b.true_alt_m == pytest.approx(1.0, abs=0.1)          # the drone really climbed
        await pilot.press("space", "space")                          # one press, one step
        assert b.session.pilot.shaper.z_target_m == pytest.approx(-1.5)
        snap = await step(app, pilot, b, 3.0)
        assert snap.reference.alt_target_m == pytest.approx(1.5)
        assert b.true_alt_m == pytest.approx(1.5, abs=0.1)
        await pilot.press("w", "w")                                  # +u twice: 0.5 m/s
        snap = await step(app, pilot, b, 2.0)
        assert snap.mode is Mode.FLYING and snap.reference.u_target_m_s == pytest.approx(0.5)
        assert snap.sample.u_m_s == pytest.approx(0.5, abs=0.1)
        x_moving = float(b.plant.x[9])
        assert 0.6 < x_moving < 1.2                                  # north at ~0.5 m/s
        await pilot.press("h")
        snap = await step(app, pilot, b, 3.0)
        assert snap.mode is Mode.HOVER and snap.reference.u_target_m_s == 0.0
        held = float(b.plant.x[9])
        snap = await step(app, pilot, b, 2.0)
        assert abs(float(b.plant.x[9]) - held) < 0.05            # holds position
        await pilot.press("l")
        b.advance_until(lambda b: b.session.pilot.mode is Mode.LANDED, 15.0)
        snap = await step(app, pilot, b, 2.5)
        assert snap.mode is Mode.LANDED and not b.drone.failsafe.armed
        assert b.plant.on_ground
        assert "N  x" in text_of(app, "#position") and "M1 1000" in text_of(app, "#motors")
        await pilot.press("escape")                                   # landed: quits at once
        await step(app, pilot, b, 0.1)
        seen["events"] = [e.text for e in snap.events]

    b, app = fly(scenario)
    assert b.done and app.return_value == "quit"
    modes = [m.value for _, m, _ in b.session.pilot.timeline]
    assert modes == ["ARMED", "FLYING", "HOVER", "FLYING", "HOVER", "LANDING", "LANDED"]
    assert "HOVER (takeoff_done)" in seen["events"] and "LANDED (landed)" in seen["events"]


def test_a_refused_key_says_why_in_the_status_bar():
    async def scenario(app, pilot, b):
        await pilot.press("l")                                        # disarmed: land?
        assert "disarmed: press T to arm and take off" in text_of(app, "#status")
        await take_off(app, pilot, b)
        await pilot.press("w", "l")                                   # land from FLYING
        assert "land from HOVER: press H first" in text_of(app, "#status")
        await pilot.press("r")
        assert "track from HOVER: press H first" in text_of(app, "#status")
        snap = await step(app, pilot, b, 0.1)
        assert snap.mode is Mode.FLYING
        assert any(e.kind == "refused" and "land from HOVER" in e.text for e in snap.events)
        assert "land from HOVER" in text_of(app, "#events")

    fly(scenario)


def test_kill_asks_to_confirm_then_cuts_the_motors():
    async def scenario(app, pilot, b):
        await take_off(app, pilot, b)
        await pilot.press("k")
        assert "press K again" in text_of(app, "#status")
        snap = await step(app, pilot, b, 0.5)
        assert snap.mode is Mode.HOVER and b.drone.failsafe.armed    # not yet
        await pilot.press("k")
        snap = await step(app, pilot, b, 0.1)
        assert snap.mode is Mode.KILL and not b.drone.failsafe.armed
        assert b.drone.esc_pwm_us == (1000, 1000, 1000, 1000)

    fly(scenario)


def test_a_held_key_ramps_the_reference():
    async def scenario(app, pilot, b):
        await take_off(app, pilot, b)
        await pilot.press(*["d"] * 6)                                 # autorepeat of D
        snap = await step(app, pilot, b, 0.1)
        assert snap.reference.v_target_m_s == pytest.approx(1.5)
        await pilot.press(*["d"] * 6)                                 # up to the 2 m/s limit
        await pilot.press("e", "e", "e")
        snap = await step(app, pilot, b, 0.1)
        assert snap.reference.v_target_m_s == pytest.approx(2.0)
        assert snap.reference.yaw_target_rad == pytest.approx(0.5236, abs=1e-3)

    fly(scenario)


def test_link_cut_link_lost_failsafe_motors_off_and_rearm():
    async def scenario(app, pilot, b):
        await take_off(app, pilot, b)
        await pilot.press("f9")                                       # debug: cut the link
        cut_us = b.now_us()
        lost_after = b.advance_until(lambda b: b.session.link.lost, 1.0)
        assert lost_after <= 0.3
        snap = await step(app, pilot, b, 0.0)
        assert snap.mode is Mode.LINK_LOST and snap.link_cut
        assert "LINK LOST" in text_of(app, "#link")
        assert "failsafe in" in text_of(app, "#link")                 # countdown running
        assert 0.0 < snap.health.failsafe_countdown_s < 0.3
        b.advance_until(lambda b: not b.drone.failsafe.motors_enabled, 1.0)
        assert (b.now_us() - cut_us) / 1e6 == pytest.approx(0.5, abs=0.05)
        assert b.drone.esc_pwm_us == (1000, 1000, 1000, 1000)         # the drone cut its motors
        snap = await step(app, pilot, b, 0.3)
        assert "motors OFF" in text_of(app, "#link") and "motors OFF" in text_of(app, "#motors")
        await pilot.press("f9")                                       # restore
        snap = await step(app, pilot, b, 0.3)
        assert snap.mode is Mode.FAILSAFE and snap.health.failsafe
        await pilot.press("space")
        assert "press T to re-arm" in text_of(app, "#status")
        await pilot.press("t")                                        # re-arm: flies again
        b.advance_until(lambda b: b.session.pilot.mode is Mode.HOVER, 8.0)
        assert b.drone.failsafe.motors_enabled
        snap = await step(app, pilot, b, 0.5)
        kinds = [(e.kind, e.text) for e in snap.events]
        assert ("link", "LINK LOST: no state from the drone") in kinds
        assert ("failsafe", "drone in failsafe: motors off") in kinds

    fly(scenario)


def test_esc_lands_first_and_a_second_esc_kills_and_quits_at_once():
    async def scenario(app, pilot, b):
        await take_off(app, pilot, b)
        await pilot.press("escape")
        snap = await step(app, pilot, b, 0.2)
        assert snap.mode is Mode.LANDING and not snap.done and snap.quit_requested
        assert "Esc again" in text_of(app, "#status")
        await pilot.press("escape")                                   # now: kill, then end
        await pilot.pause()
        assert b.done and b.session.end_reason == "Esc twice"
        assert not b.drone.failsafe.armed

    b, app = fly(scenario)
    assert app.return_value == "Esc twice"
    assert [m.value for _, m, _ in b.session.pilot.timeline][-2:] == ["LANDING", "KILL"]


def test_ctrl_c_on_the_ground_quits_without_a_kill():
    async def scenario(app, pilot, b):
        await pilot.press("ctrl+c")
        await pilot.pause()

    b, app = fly(scenario)
    assert b.done and b.session.end_reason == "Ctrl+C" and b.session.pilot.timeline == []
