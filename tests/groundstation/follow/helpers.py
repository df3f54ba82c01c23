"""Shared by the car-filter tests: perfect sensors, and a filter's errors over a drive."""

import math

import numpy as np

from tools.car_sensors import SensorModel
from tools.tune_car_filter import run_filter

#: sensors that tell the truth, bar the latency
PERFECT = SensorModel(gnss_white_m=0.0, gnss_drift_m=0.0, gnss_velocity_m_s=0.0,
                      yaw_rate_bias_rad_s=0.0, yaw_rate_noise_rad_s=0.0, accel_noise_m_s2=0.0,
                      wheel_noise_m_s=0.0, wheel_scale_error=0.0)


def fused_errors(case, filt, warmup_s=10.0):
    est = run_filter(filt, case)
    t = case.truth
    k = np.flatnonzero(t.t_s >= warmup_s)
    return np.array([math.hypot(est[i].north_m - t.north_m[i], est[i].east_m - t.east_m[i])
                     for i in k]), est
