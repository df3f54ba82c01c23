"""The powered plant: BLDC motors on a sagging LiPo, the tuning rig and motor-current spikes.

References: the closed-form steady state of :mod:`protocol.power_train` (torque balance solved
for Omega, the pack's quadratic), Ohm's law on the pack, charge = current x time, and the plain
kernel itself (which the rig-free, unpowered stepper must reproduce bit for bit).
"""

import numpy as np
import pytest

from firmware_sim.plant import Plant
from firmware_sim.plant import dynamics as dyn
from firmware_sim.plant import power_kernels as pk
from firmware_sim.plant.power import PowerState
from firmware_sim.plant.spikes import MotorSpikes, SpikeSpec
from protocol.errors import ConfigError, PresetError
from protocol.power_train import MotorModel, pack_voltage_for
from protocol.preset import load_preset, preset_setups
from protocol.state_vector import PITCH, ROLL, YAW, Q, Z

HOME = np.array([0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0, 0.0, -2.0])


def _airborne(params, **kw):
    return Plant(params, state12=HOME, hovering=True, on_ground=False, **kw)


def test_setups_of_the_kth_preset_carry_table_3():
    assert preset_setups("kth") == ("1", "2", "3", "kth")
    s2 = load_preset("kth", setup="2")
    assert s2.power.motor.kv_rpm_per_v == 4100.0 and s2.power.motor.kt_nm_per_a == 0.0021
    assert s2.rotors.thrust_coeff == 3.37e-7 and s2.power.battery.cells == 3
    kth = load_preset("kth", setup="kth")
    assert kth.power.battery.cells == 4 and kth.battery_v == pytest.approx(14.8)
    # the derived top speed is the steady state at full duty on the nominal voltage
    model = MotorModel(kth.power.motor, kth.rotors.torque_coeff)
    assert kth.motors.omega_max_rad_s == pytest.approx(model.omega_rad_s(1.0, 14.8))
    with pytest.raises(PresetError, match="setups: 1, 2, 3, kth"):
        load_preset("kth", setup="9")
    with pytest.raises(PresetError, match="no power-train setups"):
        load_preset("ae353", setup="1")


def test_unpowered_extended_stepper_reproduces_the_plain_kernel_bit_for_bit():
    params = load_preset("kth")
    a, b = _airborne(params), _airborne(params)
    for plant in (a, b):
        plant.cmd[:] = plant.cmd * np.array([1.02, 0.99, 1.01, 0.985])
        plant.set_wind((1.0, -0.5, 0.2))
    pwr, soc, ocv, pst = PowerState.unpowered()
    # five seconds of an unbalanced vehicle: it tumbles down and bounces on the ground
    dyn.rk4_steps(a.x, a.cmd, a.prm, a.alloc, a.spin, a.ext, 1e-3, 5000, a.contact)
    pk.rk4_steps_powered(b.x, b.cmd, b.prm, b.alloc, b.spin, b.ext, pwr, soc, ocv, np.zeros(4),
                         np.ones(12), 1e-3, 5000, b.contact, pst)
    assert a.contact[2] >= 2                       # touched down and lifted off again
    assert np.array_equal(a.x, b.x) and np.array_equal(a.contact, b.contact)


def test_plant_without_setup_keeps_the_plain_kernel():
    plant = _airborne(load_preset("kth"))
    assert plant.power is None and not plant._extended
    assert plant.battery_v == 14.8 and plant.power_reading() is None


@pytest.mark.parametrize("setup", ["1", "2", "kth"])
def test_steady_state_matches_the_closed_form_torque_balance_and_pack(setup):
    params = load_preset("kth", setup=setup)
    plant = _airborne(params, rig="roll")        # equal duties: the body stays level
    duty = 0.55
    plant.cmd[:] = duty * params.motors.omega_max_rad_s
    plant.advance_to(3_000_000)
    r = plant.power_reading()
    model = MotorModel(params.power.motor, params.rotors.torque_coeff)
    pack = params.power.battery
    e_v = pack.ocv_v(r.soc)
    omega = plant.x[12:16]
    assert np.ptp(omega) < 1e-9
    # the pack: V = E - R I and the ESCs pass the motors' power through
    # (the reading is of the last step's start, a few µC of charge before r.soc)
    assert r.bus_v == pytest.approx(e_v - pack.resistance_ohm * r.bus_a, rel=1e-6)
    delivered_w = sum(v * a for v, a in zip(r.motor_v, r.motor_a, strict=True))
    assert r.bus_a * r.bus_v == pytest.approx(delivered_w, rel=1e-9)
    # the motor: the speed the torque balance gives for this duty and bus voltage
    assert omega[0] == pytest.approx(model.omega_rad_s(duty, r.bus_v), rel=1e-4)
    assert r.motor_a[0] == pytest.approx(model.current_a(omega[0]), rel=1e-4)
    motor_v = [model.motor_v(omega[0])] * 4
    assert r.bus_v == pytest.approx(pack_voltage_for(motor_v, r.motor_a, e_v,
                                                     pack.resistance_ohm), rel=1e-4)
    assert r.bus_v < e_v - 0.05                   # it sags under load


def test_charge_and_energy_are_current_and_power_integrated():
    params = load_preset("kth", setup="1")
    plant = _airborne(params, rig="yaw")
    plant.cmd[:] = 0.6 * params.motors.omega_max_rad_s
    plant.advance_to(2_000_000)                   # settle
    r0 = plant.power_reading()
    charge_c = energy_j = 0.0
    for k in range(1, 1001):                      # 10 s in 10 ms: the rectangle rule
        a_before, w_before = plant.power.pst[pk.S_BUS_A], plant.power.pst[pk.S_POWER_W]
        plant.advance_to(2_000_000 + k * 10_000)
        r = plant.power_reading()
        charge_c += 0.005 * (a_before + r.bus_a)
        energy_j += 0.005 * (w_before + r.power_w)
    assert (r.charge_mah - r0.charge_mah) * 3.6 == pytest.approx(charge_c, rel=1e-4)
    assert r.energy_j - r0.energy_j == pytest.approx(energy_j, rel=1e-4)
    assert r.bus_a < r0.bus_a and r.soc < r0.soc < 1.0   # the draining pack gives less


def test_the_sagging_pack_limits_the_top_speed():
    params = load_preset("kth", setup="1")
    full = _airborne(params, rig="roll")
    full.cmd[:] = params.motors.omega_max_rad_s
    full.advance_to(2_000_000)
    v_fresh, om_fresh = full.battery_v, full.x[12]
    full.power.pst[pk.S_CHARGE_C] = 0.8 * params.power.battery.capacity_c   # 80 % drawn
    full.advance_to(4_000_000)
    assert full.battery_v < v_fresh - 0.5
    assert full.x[12] < om_fresh * 0.95


@pytest.mark.parametrize("axis,free", [("roll", (ROLL, 3)), ("pitch", (PITCH, Q)),
                                       ("yaw", (YAW, 5)), ("z", (Z, 8))])
def test_rig_holds_every_state_but_its_axis(axis, free):
    params = load_preset("kth")
    plant = _airborne(params, rig=axis)
    x0 = plant.x[:12].copy()
    plant.set_disturbance(force_ned_n=(0.3, 0.3, -0.5), moment_frd_nm=(0.01, 0.01, 0.005))
    plant.cmd[:] = plant.cmd * np.array([1.01, 0.99, 1.02, 0.98])
    plant.advance_to(500_000)
    moved = np.flatnonzero(plant.x[:12] != x0)
    assert set(moved) == set(free)


def test_spikes_are_seeded_and_kick_the_pitch_rate():
    params = load_preset("kth", setup="kth")
    spec = SpikeSpec.parse("rate_hz=5,amp_a=20,dur_ms=5")

    def fly(seed):
        plant = _airborne(params, rig="pitch",
                          spikes=MotorSpikes(spec, np.random.default_rng(seed), 1000))
        q = []
        for k in range(1, 4001):
            plant.advance_to(k * 1000)
            q.append(plant.x[Q])
        return plant, np.array(q)

    a, qa = fly(1)
    b, qb = fly(1)
    c, qc = fly(2)
    assert np.array_equal(qa, qb) and not np.array_equal(qa, qc)
    assert 8 <= a.spikes.count <= 35              # ~20 expected in 4 s
    assert np.max(np.abs(qa)) > np.radians(1.0)
    with pytest.raises(ConfigError, match="power-train setup"):
        _airborne(load_preset("kth"), spikes=MotorSpikes(spec, np.random.default_rng(0), 1000))


@pytest.mark.parametrize("text", ["rate_hz=1,amp_a=2", "rate_hz=0,amp_a=2,dur_ms=1",
                                  "rate=1,amp_a=2,dur_ms=1", "rate_hz=x,amp_a=2,dur_ms=1"])
def test_bad_spike_specs_are_config_errors(text):
    with pytest.raises(ConfigError):
        SpikeSpec.parse(text)


def test_powered_take_off_from_the_ground():
    params = load_preset("kth", setup="kth")
    plant = Plant(params)
    assert plant.on_ground
    plant.cmd[:] = 0.75 * params.motors.omega_max_rad_s
    plant.advance_to(3_000_000)
    assert not plant.on_ground and plant.x[Z] < -0.5
    assert plant.power_reading().charge_mah > 0.0
