"""The outside sensors: the lean marker sensor is the firmware's Mocap model, draw for draw;
the output sensor's noise is the Leuven case's."""

import numpy as np

from firmware_sim.sensors.mocap import Mocap
from groundstation.estimation.leuven_observer import LEUVEN_R_V
from groundstation.sim.measurement_feed import MarkerSensor, OutputSensor, PoseNow
from protocol.preset import load_preset


def test_marker_sensor_is_the_firmware_model_draw_for_draw():
    params = load_preset("ae353")
    for rotate in (True, False):
        mine = MarkerSensor(params, np.random.default_rng(11), rotate_markers=rotate)
        ref = Mocap(mine.config, np.random.default_rng(11))
        rng = np.random.default_rng(2)
        for k in range(50):
            x = rng.normal(size=12)
            a = mine.sample(k, x)
            b = ref.sample(PoseNow(k, x[9:12], x[0:3]))
            np.testing.assert_allclose(a.markers_ned_m, b.markers_ned_m, atol=1e-12)


def test_output_sensor_noise_is_the_case_studys():
    sensor = OutputSensor(load_preset("leuven"), np.random.default_rng(5))
    x = np.zeros(12)
    y = np.array([sensor.sample(k, x).y6 for k in range(4000)])
    np.testing.assert_allclose(y.std(axis=0), np.sqrt(np.diag(LEUVEN_R_V)), rtol=0.05)
