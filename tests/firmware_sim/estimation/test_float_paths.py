"""The navigator's per-sample float paths give every bit their numpy forms give, and the
innovation gate's float verdict is numpy's verdict, also within a hair of the gate."""

import itertools
import math

import numpy as np
import pytest

from firmware_sim.estimation.innovation_gate import exceeds_gate
from firmware_sim.estimation.position_kf import body_from_ned
from firmware_sim.sensors.bno055 import Bno055Reading, frd_floats, to_frd
from protocol.frames import BNO055_TO_FRD, rot_body_to_ned


def _bits(values) -> list[str]:
    return [repr(float(v)) for v in values]


def test_body_from_ned_is_the_transposed_rotation_product_bit_for_bit():
    rng = np.random.default_rng(4)
    angles = [0.0, -0.0, 0.3, -1.2, math.pi, math.pi / 2]
    vectors = [(0.0, 0.0, 9.8), (1.0, -0.0, 0.0), (-0.0, -0.0, -0.0), (0.5, 0.25, -2.0)]
    cases = [(e, v) for e in itertools.product(angles, repeat=3) for v in vectors]
    cases += [(rng.uniform(-3.2, 3.2, 3).tolist(), rng.normal(0.0, 3.0, 3).tolist())
              for _ in range(3000)]
    for euler, vec in cases:
        assert _bits(body_from_ned(euler, vec)) == _bits(rot_body_to_ned(*euler).T
                                                         @ np.array(vec))


def test_frd_floats_are_the_frame_matrix_products_bit_for_bit():
    rng = np.random.default_rng(8)
    triples = [(0.0, -0.0, 1.5), (-0.0, 0.0, -0.0), (2.0, 0.0, 0.0)]
    triples += [tuple(rng.normal(0.0, 50.0, 3).tolist()) for _ in range(500)]
    for gyro, accel in zip(triples, reversed(triples), strict=True):
        reading = Bno055Reading(7, 359.9375, -12.5, 3.0625, gyro, accel)
        euler, rates, lin = frd_floats(reading, 7.0)
        assert _bits(rates) == _bits(BNO055_TO_FRD @ np.radians(gyro))
        assert _bits(lin) == _bits(BNO055_TO_FRD @ np.asarray(accel, dtype=float))
        assert _bits(euler) == _bits(to_frd(reading, 7.0).euler_rad)


def _numpy_verdict(z, x, p, r, h, gate):
    innov = z - h @ x
    return (innov.T @ np.linalg.solve(h @ p @ h.T + r, innov)).item() > gate


@pytest.mark.parametrize("picks", [(2,), (0, 1), (3, 4)])
def test_the_gate_verdict_is_numpys_far_from_and_at_the_gate(picks):
    rng = np.random.default_rng(6)
    n, k, gate = 9, len(picks), 25.0
    h = np.zeros((k, n))
    h[range(k), picks] = 1.0
    for trial in range(400):
        a = rng.normal(size=(n, n))
        p = a @ a.T * rng.uniform(0.01, 2.0) + 0.01 * np.eye(n)
        r = np.diag(rng.uniform(0.1, 3.0, k))
        x = rng.normal(size=(n, 1))
        y = rng.normal(size=(k, 1))
        s = h @ p @ h.T + r
        nis = (y.T @ np.linalg.solve(s, y)).item()
        # scaled so the NIS lands on either side of the gate, or on it to the last bits
        scale = math.sqrt(gate / nis) * (1.0 + (trial % 7 - 3) * 1e-16 if trial % 2
                                         else rng.uniform(0.2, 2.0))
        z = h @ x + y * scale
        assert exceeds_gate(z, x, p, r, h, picks, gate) == _numpy_verdict(z, x, p, r, h, gate)


def test_a_covariance_gone_bad_is_left_to_numpy_to_judge():
    h, r = np.array([[0.0, 0.0, 1.0]]), np.array([[0.25]])
    p = np.full((3, 3), np.nan)
    assert exceeds_gate(np.ones((1, 1)), np.zeros((3, 1)), p, r, h, (2,), 25.0) is False
