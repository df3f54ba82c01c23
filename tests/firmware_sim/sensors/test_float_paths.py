"""The sensors' per-sample float paths give every bit their numpy forms give: the same draws
from the generator in the same order, the same roundings, the same zero signs."""

import math

import numpy as np
import pymap3d
import pytest

from firmware_sim.sensors.bmp280 import Bmp280, Bmp280Config, isa_pressure_pa
from firmware_sim.sensors.bno055 import GRAVITY_M_S2, Bno055, Bno055Config
from firmware_sim.sensors.gnss import KNOT_M_S, Gnss, GnssConfig
from firmware_sim.sensors.noise import GaussMarkov, quantise, quantise_float
from protocol.frames import BNO055_TO_FRD, rot_body_to_ned

from .conftest import truth_at


def _bits(values) -> list[str]:
    return [repr(float(v)) for v in values]


@pytest.mark.parametrize("lsb", [0.01, 1.0 / 16.0, 0.16, 1e-4 / 60.0, 0.1])
def test_quantise_float_is_quantise_bit_for_bit(lsb):
    rng = np.random.default_rng(2)
    ties = (np.arange(-50, 50) + 0.5) * lsb              # half-way cases: to even, as np.round
    odd = [0.0, -0.0, lsb / 4, -lsb / 4, 1e300, math.inf, -math.inf]
    values = np.concatenate([rng.normal(0.0, 100 * lsb, 2000), ties, odd])
    assert _bits(quantise_float(v, lsb) for v in values.tolist()) == _bits(quantise(values, lsb))
    assert math.isnan(quantise_float(math.nan, lsb))


def test_a_gauss_markov_step_draws_as_generator_normal_would():
    ours, ref_rng = np.random.default_rng(5), np.random.default_rng(5)
    gm = GaussMarkov(0.3, 2.0, ours, 2)
    ref = ref_rng.normal(0.0, 0.3, 2)
    for dt_s in (0.0, 0.01, 0.013, 0.0, 0.5):
        got = gm.step(dt_s)
        if dt_s > 0.0:
            phi = math.exp(-dt_s / 2.0)
            ref = phi * ref + ref_rng.normal(0.0, 0.3 * math.sqrt(1.0 - phi * phi), 2)
        assert _bits(got) == _bits(ref)


def _reference_sample(imu: Bno055, state: dict, rng: np.random.Generator, truth):
    """The BNO055 model in its numpy form (one generator call per quantity)."""
    cfg = imu.config
    dt_s = 0.0 if state.get("t") is None else (truth.t_us - state["t"]) * 1e-6
    state["t"] = truth.t_us
    for key, tau, size in (("tilt", cfg.tilt_error_tau_s, 2),
                           ("heading", cfg.heading_error_tau_s, 1)):
        if dt_s > 0.0:
            phi = math.exp(-dt_s / tau)
            sigma = math.radians(cfg.tilt_error_deg if key == "tilt" else cfg.heading_error_deg)
            state[key] = phi * state[key] + rng.normal(0.0, sigma * math.sqrt(1 - phi * phi), size)
    roll, pitch, yaw = (float(a) for a in truth.euler_rad)
    est = (roll + state["tilt"][0], pitch + state["tilt"][1], yaw + float(state["heading"][0]))
    jitter = rng.normal(0.0, cfg.euler_noise_deg, 3)
    wrap = lambda d: (d + 180.0) % 360.0 - 180.0                          # noqa: E731
    euler = (float(quantise((math.degrees(est[2]) - cfg.declination_deg + jitter[2]) % 360.0,
                            cfg.euler_lsb_deg)) % 360.0,
             wrap(float(quantise(math.degrees(est[0]) + jitter[0], cfg.euler_lsb_deg))),
             wrap(float(quantise(math.degrees(est[1]) + jitter[1], cfg.euler_lsb_deg))))
    lin = (BNO055_TO_FRD @ (truth.specific_force_frd_m_s2
                            + rot_body_to_ned(*est).T @ np.array([0.0, 0.0, GRAVITY_M_S2]))
           + state["accel_bias"] + rng.normal(0.0, cfg.accel_noise_m_s2, 3))
    lin = np.clip(quantise(lin, cfg.accel_lsb_m_s2), -cfg.accel_range_m_s2, cfg.accel_range_m_s2)
    gyro = (BNO055_TO_FRD @ np.degrees(truth.rates_frd_rad_s) + state["gyro_bias"]
            + rng.normal(0.0, cfg.gyro_noise_dps, 3))
    gyro = np.clip(quantise(gyro, cfg.gyro_lsb_dps), -cfg.gyro_range_dps, cfg.gyro_range_dps)
    return [*euler, *gyro.tolist(), *lin.tolist()]


def test_bno055_samples_are_the_numpy_models_bit_for_bit():
    cfg = Bno055Config(accel_range_m_s2=12.0)           # some samples clip
    imu, ref_rng = Bno055(cfg, np.random.default_rng(11)), np.random.default_rng(11)
    state = {"tilt": ref_rng.normal(0.0, math.radians(cfg.tilt_error_deg), 2),
             "heading": ref_rng.normal(0.0, math.radians(cfg.heading_error_deg), 1),
             "gyro_bias": ref_rng.normal(0.0, cfg.gyro_bias_dps, 3),
             "accel_bias": ref_rng.normal(0.0, cfg.accel_bias_m_s2, 3)}
    motion = np.random.default_rng(3)
    for k in range(300):
        truth = truth_at(t_us=k * 10_000 + (k % 3), euler=motion.uniform(-1.5, 1.5, 3),
                         rates=motion.normal(0.0, 0.02 if k % 2 else 2.0, 3),
                         accel=motion.normal(0.0, 4.0, 3))
        r = imu.sample(truth)
        got = [r.heading_deg, r.roll_deg, r.pitch_deg, *r.gyro_dps, *r.lin_accel_m_s2]
        assert _bits(got) == _bits(_reference_sample(imu, state, ref_rng, truth))


def test_gnss_fixes_are_the_numpy_models_bit_for_bit():
    cfg = GnssConfig(outages_s=((2.0, 2.5),))
    gnss, ref_rng = Gnss(cfg, np.random.default_rng(4)), np.random.default_rng(4)
    scale = np.array([1.0, 1.0, cfg.vert_scale])
    drift = ref_rng.normal(0.0, cfg.horiz_drift_m, 3)
    motion = np.random.default_rng(9)
    for k in range(40):
        truth = truth_at(t_us=k * 100_000, pos=motion.uniform(-500.0, 500.0, 3),
                         vel=motion.normal(0.0, 3.0, 3))
        r = gnss.sample(truth)
        if k:
            phi = math.exp(-0.1 / cfg.drift_tau_s)
            drift = phi * drift + ref_rng.normal(
                0.0, cfg.horiz_drift_m * math.sqrt(1.0 - phi * phi), 3)
        if not r.fix:
            assert k < 10 or 20 <= k < 25
            continue
        pos = truth.pos_ned_m + drift * scale + ref_rng.normal(0.0, cfg.horiz_white_m * scale)
        geo = pymap3d.ned2geodetic(*pos, cfg.origin_lat_deg, cfg.origin_lon_deg,
                                   cfg.origin_alt_m)
        vel = truth.vel_ned_m_s[:2] + ref_rng.normal(0.0, cfg.vel_sigma_m_s, 2)
        speed = float(quantise(math.hypot(*vel) / KNOT_M_S, cfg.speed_lsb_knot)) * KNOT_M_S
        course = float(quantise(math.degrees(math.atan2(vel[1], vel[0])) % 360.0,
                                cfg.course_lsb_deg)) % 360.0
        lsb = (cfg.latlon_lsb_arcmin / 60.0,) * 2 + (cfg.alt_lsb_m,)
        ref = [float(quantise(v, q)) for v, q in zip(geo, lsb, strict=True)] + [speed, course]
        assert _bits([r.lat_deg, r.lon_deg, r.alt_m, r.speed_m_s, r.course_deg]) == _bits(ref)


def test_barometer_samples_are_the_numpy_models_bit_for_bit():
    cfg = Bmp280Config()
    baro, ref_rng = Bmp280(cfg, np.random.default_rng(6)), np.random.default_rng(6)
    drift = ref_rng.normal(0.0, cfg.drift_m, 1)
    for k in range(200):
        truth = truth_at(t_us=k * 40_000, pos=(0.0, 0.0, -0.05 * k))
        got = baro.sample(truth).pressure_pa
        if k:
            phi = math.exp(-0.04 / cfg.drift_tau_s)
            drift = phi * drift + ref_rng.normal(0.0, cfg.drift_m * math.sqrt(1 - phi * phi), 1)
        alt = (cfg.origin_alt_m - float(truth.pos_ned_m[2]) + float(drift[0])
               + ref_rng.normal(0.0, cfg.noise_m))
        assert _bits([got]) == _bits([quantise(isa_pressure_pa(alt), cfg.pressure_lsb_pa)])
