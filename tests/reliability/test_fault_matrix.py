"""The fault x outcome matrix of the nRF24 vehicle, in lockstep: each cell injects one fault
into a flight through every byte of the emulated link and asserts its outcome (hover held,
failsafe within its bound, recovered after re-arm) and that the counters stay consistent.

The cells with real processes (a quadsim killed, a silent MAVLink peer) are in
``test_fault_processes.py``; the CAN bus cells in ``test_fault_can.py``.  ``pytest -s`` prints
each cell's figures.
"""

import numpy as np
import pytest

from firmware_sim.scheduler import s_to_us
from groundstation.events import LinkBack, LinkLost, ModeChanged
from groundstation.teleop.modes import Mode

from .rig import build, check_radio_counters, fly, scripted

FAILSAFE_S = 0.5
PERIOD_S = 0.01                 # the kth drone's loop
LINK_LOST_S = 0.25              # PROTOCOL.md §4
POLL_S = 0.005                  # the ground station's timer polls in lockstep

#: cell: (loss model, serial garble, bound on the hover error after 5 s, m)
HOVER_CELLS = {
    "no fault": ("none", 0.0, 0.05),
    "iid loss 10 %": ("iid:p=0.1", 0.0, 0.05),
    "iid loss 30 %": ("iid:p=0.3", 0.0, 0.08),
    "iid loss 50 %": ("iid:p=0.5", 0.0, 0.15),
    "bursty loss 10 %, 50 ms spells": ("ge:p_good=0.01,p_bad=0.95,bad_ms=50,good_ms=450",
                                       0.0, 0.2),
    "bit errors 1e-4": ("ber:1e-4", 0.0, 0.05),
    "serial garbage 1 %": ("none", 0.01, 0.05),
}


@pytest.mark.parametrize("cell", list(HOVER_CELLS))
def test_hover_is_held(cell):
    loss, garble, bound_m = HOVER_CELLS[cell]
    flown = fly(build("hover", duration_s=10.0, seed=21, loss=loss, serial_garble=garble))
    r = flown.result
    err = flown.max_err_after(5.0)
    print(f"\n{cell}: hover held, max error {err * 100:.1f} cm (bound {bound_m * 100:.0f}); "
          f"radio sent {r['radio']['sent']} acked {r['radio']['acked']} lost "
          f"{r['radio']['lost']} retransmits {r['radio']['retransmits']} crc "
          f"{r['radio']['crc_errors']}; serial drops {r['link']['drops']}")
    assert err < bound_m
    assert r["drone"]["failsafe_events"] == 0 and r["link"]["failsafe_events"] == 0
    check_radio_counters(r)
    link = r["link"]
    assert link["acked"] + link["lost"] <= link["sent"]
    if loss.startswith(("iid", "ge")):
        assert r["radio"]["retransmits"] > 0  # the fault really happened
    if loss.startswith("ber"):
        assert r["radio"]["crc_errors"] > 0
    if garble:
        drops = link["drops"]
        assert drops["crc"] + drops["cobs"] > 20 and link["crc_errors"] == drops["crc"]


def test_bursty_loss_with_long_spells_trips_the_failsafe_within_its_bound():
    """30 % bursty loss in spells of 300 ms on average: some spells outlast the 0.5 s timeout
    and the drone cuts its motors exactly 0.5 s after its last valid command."""
    run = build("hover", duration_s=20.0, seed=22,
                loss="ge:p_good=0,p_bad=1,good_ms=700,bad_ms=300")
    drone = run.vehicle.drone
    valid_at: list[int] = []
    decode = drone.decoder.decode

    def noted(payload):
        cmd = decode(payload)
        if cmd is not None:
            valid_at.append(run.vehicle.scheduler.now_us())
        return cmd

    drone.decoder.decode = noted
    flown = fly(run)
    off_us = drone.motors_off_at_us
    assert off_us, "no spell outlasted the timeout"
    for t_off in off_us:
        last = max(t for t in valid_at if t < t_off)
        assert FAILSAFE_S <= (t_off - last) / 1e6 <= FAILSAFE_S + PERIOD_S
    check_radio_counters(flown.result)
    print(f"\nbursty 30 %, 300 ms spells: {len(off_us)} failsafes, motors off "
          f"{FAILSAFE_S:.2f} s after the last valid command each time")


@pytest.mark.parametrize("where", ["serial (cable pulled at the laptop)", "radio (out of range)"])
def test_an_outage_trips_the_failsafe_and_the_drone_recovers_after_re_arm(where):
    cut_s, back_s = 4.0, 5.5
    flight = scripted("t,wait:8,t,wait:6", debug_cut=where.startswith("serial"), seed=23)
    vehicle, sched = flight.vehicle, flight.vehicle.scheduler
    if where.startswith("serial"):
        cut = flight.flight.opened.cut
        sched.at(s_to_us(cut_s), lambda now: cut.set(True), name="cut")
        sched.at(s_to_us(back_s), lambda now: cut.set(False), name="uncut")
    else:
        vehicle.air.cut(s_to_us(cut_s))
        vehicle.air.restore(s_to_us(back_s))
    result = flight.run(limit_s=16.0)
    lost = flight.first(LinkLost, cut_s)
    back = flight.first(LinkBack, cut_s)
    off = vehicle.drone.motors_off_at_us
    assert lost is not None and lost.t_us / 1e6 - cut_s <= LINK_LOST_S + PERIOD_S + POLL_S
    assert len(off) == 1 and cut_s < off[0] / 1e6 <= cut_s + FAILSAFE_S + PERIOD_S
    assert back is not None and back.t_us / 1e6 >= back_s
    failsafe = flight.first(ModeChanged, back_s)
    assert failsafe is not None and failsafe.mode is Mode.FAILSAFE
    assert flight.alt_at(back_s) < 0.1                  # it fell and stays off ...
    assert len(vehicle.drone.failsafe.record.armed_at_us) == 2  # ... until T re-arms it
    assert 0.8 < flight.alt_at(15.5) < 1.4                   # flying again (its take-off)
    stats = vehicle.stats()
    check_radio_counters(stats)
    print(f"\n{where}: LINK LOST after {lost.t_us / 1e6 - cut_s:.3f} s, motors off after "
          f"{off[0] / 1e6 - cut_s:.3f} s, link back at {back.t_us / 1e6:.2f} s, re-armed, "
          f"altitude at the end {flight.alt_at(15.5):.2f} m; final mode {result['final_mode']}")


def test_a_late_ground_station_still_holds_the_hover(monkeypatch):
    """Scheduler jitter: the ground station answers each state 0-8 ms late (a loaded laptop
    on a 10 ms cycle); each answer still rides on the next cycle's ACK."""
    from groundstation.sim import embedded_link

    jitter = np.random.default_rng(24)
    late = []

    class LateClock(embedded_link.LockstepClock):
        def attach(self, session):
            poll, sched, arrival = session.poll, self.scheduler, self.arrival

            def on_arrival():
                while True:
                    yield arrival
                    delay = int(jitter.integers(0, 8_000))
                    late.append(delay)
                    yield delay
                    poll(sched.now_us())

            sched.spawn(on_arrival(), priority=5, name="gs-arrival-late")
            sched.every(self.timer_period_us, poll, priority=6, name="gs-timers")

    monkeypatch.setattr(embedded_link, "LockstepClock", LateClock)
    flown = fly(build("hover", duration_s=10.0, seed=24))
    r = flown.result
    ages = {int(k): v for k, v in r["drone"]["pwm_age_cycles"].items()}
    err = flown.max_err_after(5.0)
    print(f"\nground station 0-8 ms late: hover error {err * 100:.1f} cm, answers' age in "
          f"cycles {ages}, {len(late)} late polls")
    assert len(late) > 1000 and max(late) > 7000
    assert err < 0.1 and r["drone"]["failsafe_events"] == 0
    check_radio_counters(r)


@pytest.mark.parametrize("which", ["downlink", "uplink"])
def test_a_silent_mavlink_link_mid_flight(which):
    """The Pixhawk over MAVLink, one direction silent for 7 s in mid-flight: the vehicle's
    silence is LINK LOST on the ground within 0.5 s and the flight resumes when it speaks
    again; the ground station's silence trips the vehicle's GCS-loss failsafe after
    FS_GCS_TIMEOUT (5 s): it lands."""
    from groundstation.links.mavlink_link import LOST_AFTER_US
    from tools.soak import Gate

    silent_s, back_s = 6.0, 13.0
    flight = scripted("t,wait:20", url="embedded:pixhawk", preset="borgwarner", seed=26)
    link = flight.flight.opened.link
    gate = link.transport = Gate(link.transport)
    sched = flight.flight.clock.scheduler

    def set_gate(open_: bool):
        def flip(_now):
            if which == "downlink":
                gate.down = open_
            else:
                gate.up = open_
        return flip

    sched.at(s_to_us(silent_s), set_gate(False), name="silence")
    sched.at(s_to_us(back_s), set_gate(True), name="speak")
    flight.run(limit_s=back_s + 4.0)
    stats = flight.vehicle.stats()
    alt_before = flight.alt_at(silent_s)
    assert alt_before > 0.8
    if which == "downlink":
        lost = flight.first(LinkLost, silent_s)
        back = flight.first(LinkBack, back_s)
        assert lost is not None and (lost.t_us / 1e6 - silent_s) <= LOST_AFTER_US / 1e6 + 0.03
        assert back is not None and back.t_us / 1e6 - back_s < 0.1
        assert stats["gcs_failsafe_events"] == 0 and stats["armed"]  # it heard us throughout
        assert abs(flight.alt_at(back_s) - alt_before) < 0.2        # and held its hover
        outcome = f"LINK LOST after {lost.t_us / 1e6 - silent_s:.3f} s, back at once"
    else:
        trip_s = stats["gcs_failsafe_at_s"]
        # 5 s after the last GCS heartbeat (1 Hz), sent up to 1 s before the silence began
        assert len(trip_s) == 1 and 4.0 <= trip_s[0] - silent_s <= 5.0 + 0.05
        assert flight.alt_at(back_s) < alt_before - 0.3               # landing by itself
        outcome = f"GCS failsafe after {trip_s[0] - silent_s:.2f} s: mode {stats['mode']}"
    print(f"\nMAVLink {which} silent {back_s - silent_s:.0f} s: {outcome}")
