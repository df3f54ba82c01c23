"""The ground station restarted mid-flight (its process killed, a new one opening the port),
with authenticated commands: the new one signs above every counter the old one used (the
counter file), so the drone takes its commands from the first; finding the drone armed and in
the air, it holds it where it is instead of disarming it.  A ground station that forgot its
counter is refused, command after command, and the drone's failsafe cuts its motors."""

from groundstation.flight import FlightSpec, build_flight
from groundstation.links.registry import SimVehicle
from groundstation.links.serial_open import pwm_signer
from groundstation.teleop.script import parse_key_script
from protocol.pwm import PwmSigner
from protocol.pwm_key import read_pwm_key

from .rig import BENCHES, register_rig, write_key

KILLED_AT_S = 4.0
END_S = 14.0


def ground_station(bench: str, key, keys: str):
    return build_flight(FlightSpec(url=f"rig:{bench}", pwm_key=key, sim=SimVehicle(seed=25),
                                   script=parse_key_script(keys), peer_timeout_s=None))


def restart(tmp_path, bench: str, signer):
    register_rig()
    key = write_key(tmp_path / "pwm.key")
    BENCHES[bench] = {"signer": signer}
    first = ground_station(bench, key, "t,wait:30")
    first.run(limit_s=KILLED_AT_S)
    first.close("killed")  # nothing saved on the way out: the counter file is all there is
    vehicle = BENCHES[bench]["vehicle"]
    at_kill = {"alt_m": -float(vehicle.plant.x[11]), "valid": vehicle.drone.decoder.valid,
               "counter": vehicle.drone.decoder._verifier.last_counter}
    second = ground_station(bench, key, "wait:1,t,wait:8")
    second.run(limit_s=END_S)
    second.close("end")
    del BENCHES[bench]
    return first, second, vehicle, at_kill


def test_a_restarted_ground_station_goes_on_above_its_counter_and_holds_the_drone(tmp_path):
    first, second, vehicle, at_kill = restart(tmp_path, "restart", pwm_signer)
    drone = vehicle.drone
    old, new = first.opened.link.signer, second.opened.link.signer
    assert at_kill["alt_m"] > 0.8                      # flying when the process died
    record = drone.failsafe.record
    # the new process signs above the old one, so its very first commands are taken, and it
    # found the drone flying: it holds it there (T is refused: already flying)
    assert new.last_counter > old.last_counter > 300
    assert drone.decoder.rejected["replay"] == 0
    assert record.disarmed_at_us == [] and len(record.armed_at_us) == 1
    assert record.failsafe_events == 0
    timeline = second.session.pilot.timeline
    assert [(mode.value, cause) for _, mode, cause in timeline] == [("HOVER", "found_flying")]
    alt_end_m = -float(vehicle.plant.x[11])
    assert abs(alt_end_m - at_kill["alt_m"]) < 0.3          # held near where it was
    print(f"\nground station restarted at {KILLED_AT_S:g} s ({at_kill['alt_m']:.2f} m up): "
          f"taken over in HOVER, counter {old.last_counter} -> {new.last_counter}, no command "
          f"refused, never disarmed; {alt_end_m:.2f} m up at {END_S:g} s")
    assert second.result()["link"]["pwm_auth"] is True


def test_a_ground_station_that_forgot_its_counter_is_refused_until_it_passes_it(tmp_path):
    forgetful = lambda request: PwmSigner(read_pwm_key(request.pwm_key))  # noqa: E731
    _, _, vehicle, at_kill = restart(tmp_path, "forgetful", forgetful)
    drone = vehicle.drone
    # every counter it signs up to the old one's last is refused as a replay: for as long as
    # the first ground station had flown (4 s here; hours in a real flight) ...
    # (and one or two still on their way through the ground MCU when it died)
    assert at_kill["counter"] <= drone.decoder.rejected["replay"] <= at_kill["counter"] + 2
    assert at_kill["counter"] > 300
    assert drone.failsafe.record.failsafe_events == 1   # ... so the failsafe cuts the motors
    assert KILLED_AT_S < drone.motors_off_at_us[0] / 1e6 <= KILLED_AT_S + 0.5 + 0.01
