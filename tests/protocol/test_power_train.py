"""Power-train setups: the closed-form motor and pack, their inversion for the ESC pulse, and
the setup tables' validation."""

import math
from importlib import resources

import numpy as np
import pytest

from protocol.errors import PresetError
from protocol.mixer import actuation_for
from protocol.power_train import MotorModel, pack_voltage_for
from protocol.preset import load_preset, parse_preset

KTH_TEXT = (resources.files("protocol") / "presets" / "kth.toml").read_text()


@pytest.mark.parametrize("setup", ["1", "2", "3", "kth"])
def test_steady_speed_and_duty_invert_each_other_and_balance_the_torque(setup):
    params = load_preset("kth", setup=setup)
    model = MotorModel(params.power.motor, params.rotors.torque_coeff)
    v = params.power.battery.nominal_v
    for omega in (300.0, 1000.0, 1800.0):
        duty = model.duty(omega, v)
        assert model.omega_rad_s(duty, v) == pytest.approx(omega, rel=1e-12)
        m = params.power.motor
        i = (duty * v - m.ke_v_s_per_rad * omega) / m.resistance_ohm
        # Kt (i - I0) = d Omega^2: the rotor neither speeds up nor slows down
        assert m.kt_nm_per_a * (i - m.no_load_current_a) == pytest.approx(
            params.rotors.torque_coeff * omega**2, rel=1e-9)


def test_setup_2_hovers_with_table_5s_voltage_and_its_high_current():
    # Table 5: setup 2's small, fine-pitch propellers need the highest speed, voltage (8 V)
    # and current of the three
    figures = {}
    for setup in ("1", "2", "3"):
        p = load_preset("kth", setup=setup)
        model = MotorModel(p.power.motor, p.rotors.torque_coeff)
        hover = math.sqrt(p.weight_n / (4 * p.rotors.thrust_coeff))
        figures[setup] = (model.motor_v(hover), model.current_a(hover))
    assert figures["2"][0] == pytest.approx(8.0, abs=0.6)
    assert figures["2"][1] > 1.2 * max(figures["1"][1], figures["3"][1])
    assert figures["2"][0] > max(figures["1"][0], figures["3"][0]) + 2.0


def test_pack_voltage_solves_ohms_law_with_power_through_the_escs():
    v = pack_voltage_for([5.0] * 4, [10.0] * 4, 12.0, 0.024)
    assert v == pytest.approx(12.0 - 0.024 * 200.0 / v, rel=1e-12)
    with pytest.raises(ValueError, match="cannot deliver"):
        pack_voltage_for([5.0] * 4, [1000.0] * 4, 12.0, 0.024)


def test_powered_actuation_pulses_hold_the_wanted_wrench_on_the_nominal_voltage():
    params = load_preset("kth", setup="1")
    act = actuation_for(params)
    hover = act.hover_wrench
    pwm, produced, saturated = act.realise(hover)
    assert not saturated and np.allclose(produced, hover)
    command = act.command_list_from_pwm(pwm)
    # what the ESCs make of those pulses holds the hover thrust (to the pulse's 1 µs rounding)
    assert act.wrench_from_command(command)[0] == pytest.approx(hover[0], rel=5e-3)
    assert np.allclose(act.wrench_from_command(act.command_from_wrench(hover)), hover,
                       atol=1e-9)
    # a plain linear-in-speed pulse would have asked ~10 % more duty at hover
    linear = actuation_for(load_preset("kth")).realise(hover)[0]
    assert pwm[0] < linear[0]


@pytest.mark.parametrize("old, new, key", [
    ("usable_mah = 4000.0                  # §10.8: 80 %", "usable_mah = 6000.0  #",
     "setups.1.battery.usable_mah"),
    ("burst_a = 45.0 ", "burst_a = 5.0 ", "setups.1.esc.burst_a"),
    ("3.27, 3.61, 3.69", "3.27, 3.80, 3.69", "battery_cell.ocv_v"),
    ("kv_rpm_per_v = 2305.0", "kv_rpm_per_v = -1.0", "setups.1.motor.kv_rpm_per_v"),
    ("resistance_ohm = 0.070", "resistance_ohm = 9.0", "setups.1.motor"),
])
def test_bad_setup_values_name_their_key(old, new, key):
    assert old in KTH_TEXT
    with pytest.raises(PresetError) as err:
        parse_preset(KTH_TEXT.replace(old, new), source="kth.toml", setup="1")
    assert key in str(err.value)


def test_table_5_rides_with_the_thesis_setups_only():
    assert load_preset("kth", setup="2").power.reported.flight_time_min == 7.0
    assert load_preset("kth", setup="3").power.reported.rated_power_w == 160.0
    assert load_preset("kth", setup="kth").power.reported is None


def test_a_preset_without_a_setup_is_unchanged():
    plain = load_preset("kth")
    assert plain.power is None and plain.motors.omega_max_rad_s == 1800.0
    assert type(actuation_for(plain)).__name__ == "RotorActuation"
