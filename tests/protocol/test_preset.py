"""Vehicle presets: every shipped one loads and is physically sane; bad ones fail clearly."""

import re

import numpy as np
import pytest

from protocol.errors import PresetError
from protocol.mixer import actuation_for
from protocol.preset import SHIPPED, load_preset, parse_preset


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_preset_hovers_at_m_g_within_limits(name):
    params = load_preset(name)
    act = actuation_for(params)
    pwm, saturated = act.pwm_from_wrench(act.hover_wrench)
    assert not saturated
    # the ESC quantises to 1 µs; the thrust it realises is m g to 0.5 %
    fz = act.wrench_from_command(act.command_from_pwm(pwm))[0]
    assert fz == pytest.approx(params.mass_kg * params.gravity_m_s2, rel=5e-3)
    assert 2.0 <= params.thrust_to_weight() <= 4.0


def test_leuven_hover_voltage_squared_matches_the_case_study():
    p = load_preset("leuven")
    # v^2 = m g / (4 k cm) = 40.875 V^2 with cm = 1e4 (omega^2 = cm v^2)
    omega_sq = p.mass_kg * p.gravity_m_s2 / (4 * p.rotors.thrust_coeff)
    assert omega_sq / 1e4 == pytest.approx(40.875, rel=1e-4)


def test_preset_file_by_path(tmp_path):
    text = load_preset_text("kth").replace('name = "kth"', 'name = "mine"')
    path = tmp_path / "mine.toml"
    path.write_text(text)
    assert load_preset(str(path)).name == "mine"


def load_preset_text(name):
    from importlib import resources
    return (resources.files("protocol") / "presets" / f"{name}.toml").read_text()


@pytest.mark.parametrize("mutate, key", [
    (lambda t: t.replace("mass_kg = 1.0", "# no mass"), "body.mass_kg"),
    (lambda t: t.replace("mass_kg = 1.0", "mass_kg = -1.0"), "body.mass_kg"),
    (lambda t: t.replace("angles_deg = [90.0, 180.0, 270.0, 0.0]",
                         "angles_deg = [90.0, 90.0, 90.0, 90.0]"), "rotors"),
    (lambda t: t.replace('spins = ["cw", "ccw", "cw", "ccw"]', 'spins = ["cw", "cw", "cw", "cw"]'),
     "rotors"),
    (lambda t: t.replace("omega_max_rad_s = 1800.0", "omega_max_rad_s = 500.0"),
     "motors.omega_max_rad_s"),
    (lambda t: t.replace("control_hz = 100", "control_hz = 300"), "rates.control_hz"),
    (lambda t: t.replace('"cw", "ccw", "cw", "ccw"', '"cw", "ccw", "up", "ccw"'),
     "rotors.spins[2]"),
])
def test_bad_preset_names_file_and_key(tmp_path, mutate, key):
    path = tmp_path / "bad.toml"
    path.write_text(mutate(load_preset_text("kth")))
    with pytest.raises(PresetError) as info:
        load_preset(str(path))
    message = str(info.value)
    assert str(path) in message and key in message
    assert "\n" not in message


def test_not_toml_and_missing_file_are_preset_errors(tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text("mass = [")
    with pytest.raises(PresetError, match="not valid TOML"):
        load_preset(str(bad))
    with pytest.raises(PresetError, match="no such preset"):
        load_preset("not-a-preset")
    with pytest.raises(PresetError, match="cannot read"):
        load_preset(str(tmp_path / "missing.toml"))


def test_every_value_in_a_shipped_preset_carries_a_source_comment():
    # DESIGN.md §6: each value with its source beside it
    for name in SHIPPED:
        text = load_preset_text(name)
        for section in ("[body]", "[rotors]", "[motors]", "[wrench]"):
            if section not in text:
                continue
            block = text.split(section, 1)[1].split("\n[", 1)[0]
            for line in block.splitlines():
                if re.match(r"^\w+ *=", line) and "gain = 1.0" not in line \
                        and not line.startswith("pwm_") and "#" not in line:
                    raise AssertionError(f"{name}: {line!r} has no source comment")


def test_parse_preset_rejects_both_rotors_and_wrench():
    text = load_preset_text("kth") + "\n[wrench]\nfz_max_n = 30.0\ntau_max_nm = 1.0\n"
    with pytest.raises(PresetError, match="exactly one"):
        parse_preset(text, source="t")


def test_allocation_is_full_rank_for_every_preset():
    from protocol.mixer import allocation_matrix
    for name in SHIPPED:
        p = load_preset(name)
        if p.rotors is not None:
            assert np.linalg.matrix_rank(allocation_matrix(p)) == 4


def test_ae353_preset_carries_the_mocap_markers_the_sensor_and_observer_use():
    from firmware_sim.sensors.mocap import AE353_MARKERS_FRD_M as SENSOR
    from groundstation.estimation.mocap_observer import AE353_MARKERS_FRD_M as OBSERVER
    mocap = load_preset("ae353").mocap
    assert mocap.markers_frd_m == SENSOR == OBSERVER
    assert mocap.sigma_m == 0.01
    assert load_preset("kth").mocap is None
