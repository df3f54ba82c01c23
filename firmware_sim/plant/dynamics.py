"""Compiled rigid-body kernels: the equations of motion and a fixed-step RK4 with ground contact.

State (16): the 12 states of :mod:`protocol.state_vector` followed by the four actuator states
(rotor speeds in rad/s, or the applied wrench for a wrench-input preset).  Scalar code under numba:
for a 16-element state, loops over floats beat numpy's per-call overhead by two orders of
magnitude (FIELD-NOTES: numpy 8x real time, numba thousands).

Parameter vector ``prm`` (float64), indices in :mod:`.layout`; ``alloc`` (4, 4) maps rotor
speeds squared to the wrench; ``spin`` (4) is +1 where a rotor spins about body +z; ``ext`` (9)
holds the external force (NED, N), external moment (FRD, N*m) and wind (NED, m/s).

Each kernel carries the one signature the plant calls it with (C-contiguous float64 arrays);
:mod:`.kernels` compiles them all before any flight (ahead of time, or eagerly under the JIT).
A kernel compiled lazily at its first call would stall a real-time vehicle the first time that
path runs (the accelerometer kernel runs only once the vehicle leaves the ground: a 0.4 s
compile there is a LINK LOST at every first take-off).
"""

from __future__ import annotations

import math

import numpy as np

from .layout import (  # noqa: F401 - the layout is this module's too
    E_FORCE,
    E_MOMENT,
    E_WIND,
    N_PLANT_STATES,
    N_PRM,
    P_G,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_JR,
    P_KD_QUAD,
    P_KD_X,
    P_KD_Y,
    P_KD_Z,
    P_MASS,
    P_TAU,
    P_WRENCH_MODE,
)
from .signed_kernel import kernel


@kernel("void(f8[::1], f8[:, ::1], f8[::1], f8[::1])")
def wrench_of(x, alloc, prm, out):
    """Body wrench [fz, tau_x, tau_y, tau_z] from the actuator states x[12:16]."""
    if prm[P_WRENCH_MODE] > 0.5:
        for i in range(4):
            out[i] = x[12 + i]
        return
    for i in range(4):
        acc = 0.0
        for j in range(4):
            om = x[12 + j]
            acc += alloc[i, j] * om * om
        out[i] = acc


@kernel("void(f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1])")
def derivative(x, cmd, prm, alloc, spin, ext, dx):
    """dx/dt of the 16-state model for actuator command ``cmd`` (see module docstring)."""
    roll, pitch, yaw = x[0], x[1], x[2]
    p, q, r = x[3], x[4], x[5]
    u, v, w = x[6], x[7], x[8]
    m = prm[P_MASS]
    ixx, iyy, izz = prm[P_IXX], prm[P_IYY], prm[P_IZZ]
    g = prm[P_G]

    # wrench from the actuator states, inline (no temporaries in the hot path)
    if prm[P_WRENCH_MODE] > 0.5:
        fz, tx, ty, tz = x[12], x[13], x[14], x[15]
    else:
        o0, o1, o2, o3 = x[12] * x[12], x[13] * x[13], x[14] * x[14], x[15] * x[15]
        fz = alloc[0, 0] * o0 + alloc[0, 1] * o1 + alloc[0, 2] * o2 + alloc[0, 3] * o3
        tx = alloc[1, 0] * o0 + alloc[1, 1] * o1 + alloc[1, 2] * o2 + alloc[1, 3] * o3
        ty = alloc[2, 0] * o0 + alloc[2, 1] * o1 + alloc[2, 2] * o2 + alloc[2, 3] * o3
        tz = alloc[3, 0] * o0 + alloc[3, 1] * o1 + alloc[3, 2] * o2 + alloc[3, 3] * o3

    # actuator lag (rotor speeds or wrench); tau == 0 means the command applies at once and the
    # stepper copies it in, so the derivative is zero here
    tau = prm[P_TAU]
    omega_dot_spin = 0.0
    for i in range(4):
        if tau > 0.0:
            dx[12 + i] = (cmd[i] - x[12 + i]) / tau
        else:
            dx[12 + i] = 0.0
    # gyroscopic coupling of the spinning rotors, and the reaction to spinning them up
    h = 0.0
    if prm[P_WRENCH_MODE] < 0.5:
        jr = prm[P_JR]
        for i in range(4):
            h += jr * spin[i] * x[12 + i]
            omega_dot_spin += jr * spin[i] * dx[12 + i]

    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # body -> NED rotation (ZYX)
    r00 = cp * cy
    r01 = sr * sp * cy - cr * sy
    r02 = cr * sp * cy + sr * sy
    r10 = cp * sy
    r11 = sr * sp * sy + cr * cy
    r12 = cr * sp * sy - sr * cy
    r20 = -sp
    r21 = sr * cp
    r22 = cr * cp

    # air-relative velocity in body axes, drag, external force rotated into the body
    wn, we, wd = ext[E_WIND], ext[E_WIND + 1], ext[E_WIND + 2]
    ur = u - (r00 * wn + r10 * we + r20 * wd)
    vr = v - (r01 * wn + r11 * we + r21 * wd)
    wrl = w - (r02 * wn + r12 * we + r22 * wd)
    speed = math.sqrt(ur * ur + vr * vr + wrl * wrl)
    kq = prm[P_KD_QUAD]
    fn, fe, fd = ext[E_FORCE], ext[E_FORCE + 1], ext[E_FORCE + 2]
    fx = -prm[P_KD_X] * ur - kq * speed * ur + r00 * fn + r10 * fe + r20 * fd
    fy = -prm[P_KD_Y] * vr - kq * speed * vr + r01 * fn + r11 * fe + r21 * fd
    fzb = -prm[P_KD_Z] * wrl - kq * speed * wrl + r02 * fn + r12 * fe + r22 * fd - fz

    # Euler angle rates (ZYX)
    tp = sp / cp
    dx[0] = p + (q * sr + r * cr) * tp
    dx[1] = q * cr - r * sr
    dx[2] = (q * sr + r * cr) / cp
    # Euler's equations with rotor gyroscopics: I w' = tau - w x (I w) - w x (0, 0, h)
    mx, my, mz = ext[E_MOMENT], ext[E_MOMENT + 1], ext[E_MOMENT + 2]
    dx[3] = (tx + mx + (iyy - izz) * q * r - q * h) / ixx
    dx[4] = (ty + my + (izz - ixx) * p * r + p * h) / iyy
    dx[5] = (tz + mz + (ixx - iyy) * p * q - omega_dot_spin) / izz
    # body-frame translation: v' = F/m + R^T g - w x v
    dx[6] = fx / m - g * sp + r * v - q * w
    dx[7] = fy / m + g * sr * cp + p * w - r * u
    dx[8] = fzb / m + g * cr * cp + q * u - p * v
    # NED position
    dx[9] = r00 * u + r01 * v + r02 * w
    dx[10] = r10 * u + r11 * v + r12 * w
    dx[11] = r20 * u + r21 * v + r22 * w


@kernel("void(f8[::1], f8[::1])")
def _touch_down(x, contact):
    """Rest on the ground: record the vertical speed at impact, level the body, keep yaw."""
    roll, pitch = x[0], x[1]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    contact[1] = -sp * x[6] + sr * cp * x[7] + cr * cp * x[8]
    contact[2] += 1.0
    contact[0] = 1.0
    x[11] = 0.0
    x[0] = 0.0
    x[1] = 0.0
    for i in range(3, 9):
        x[i] = 0.0


@kernel("void(f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8, i8, f8[::1])")
def rk4_steps(x, cmd, prm, alloc, spin, ext, dt_s, n_steps, contact):
    """Advance ``x`` in place by ``n_steps`` RK4 steps of ``dt_s`` with ground contact.

    ``contact`` (3) is in/out: [on_ground flag, touchdown speed of the last landing (m/s),
    number of touchdowns].  The ground is the plane z = 0 (NED, down positive): while resting
    there the body is held level and still until the thrust exceeds the weight.
    """
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    wr = np.empty(4)
    instant = prm[P_TAU] <= 0.0
    for _ in range(n_steps):
        if instant:
            for i in range(4):
                x[12 + i] = cmd[i]
        if contact[0] > 0.5:
            if not instant:
                for i in range(4):
                    x[12 + i] += (cmd[i] - x[12 + i]) * (1.0 - math.exp(-dt_s / prm[P_TAU]))
            wrench_of(x, alloc, prm, wr)
            if wr[0] <= prm[P_MASS] * prm[P_G] + ext[E_FORCE + 2]:
                continue
            contact[0] = 0.0
        derivative(x, cmd, prm, alloc, spin, ext, k1)
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt_s * k1[i]
        derivative(xt, cmd, prm, alloc, spin, ext, k2)
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt_s * k2[i]
        derivative(xt, cmd, prm, alloc, spin, ext, k3)
        for i in range(n):
            xt[i] = x[i] + dt_s * k3[i]
        derivative(xt, cmd, prm, alloc, spin, ext, k4)
        for i in range(n):
            x[i] += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if x[11] > 0.0:
            _touch_down(x, contact)


@kernel("void(f8[::1], f8[::1], f8[:, ::1], f8[::1], f8[::1])")
def specific_force_frd(x, prm, alloc, ext, out):
    """What an ideal accelerometer reads (FRD, m/s^2): non-gravitational force per unit mass."""
    wr = np.empty(4)
    wrench_of(x, alloc, prm, wr)
    roll, pitch, yaw = x[0], x[1], x[2]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r = np.empty((3, 3))
    r[0, 0] = cp * cy
    r[0, 1] = sr * sp * cy - cr * sy
    r[0, 2] = cr * sp * cy + sr * sy
    r[1, 0] = cp * sy
    r[1, 1] = sr * sp * sy + cr * cy
    r[1, 2] = cr * sp * sy - sr * cy
    r[2, 0] = -sp
    r[2, 1] = sr * cp
    r[2, 2] = cr * cp
    body = np.empty(3)
    wind_b = np.empty(3)
    f_ext = np.empty(3)
    for i in range(3):
        wind_b[i] = r[0, i] * ext[E_WIND] + r[1, i] * ext[E_WIND + 1] + r[2, i] * ext[E_WIND + 2]
        f_ext[i] = r[0, i] * ext[E_FORCE] + r[1, i] * ext[E_FORCE + 1] + r[2, i] * ext[E_FORCE + 2]
    vr0, vr1, vr2 = x[6] - wind_b[0], x[7] - wind_b[1], x[8] - wind_b[2]
    speed = math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2)
    kq = prm[P_KD_QUAD]
    body[0] = -prm[P_KD_X] * vr0 - kq * speed * vr0 + f_ext[0]
    body[1] = -prm[P_KD_Y] * vr1 - kq * speed * vr1 + f_ext[1]
    body[2] = -prm[P_KD_Z] * vr2 - kq * speed * vr2 + f_ext[2] - wr[0]
    m = prm[P_MASS]
    for i in range(3):
        out[i] = body[i] / m
