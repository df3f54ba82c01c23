"""Compiled kernels of the powered and the rig plant: BLDC motors on a sagging LiPo, locked axes.

The plain plant (:mod:`.dynamics`) takes rotor speeds with a first-order lag; this stepper
replaces that lag by the power train of :mod:`protocol.power_train` when a setup is flown, and
holds every state the test rig locks.  The rigid body is :func:`.dynamics.derivative` itself,
called with a zero motor lag (its rotor derivatives are then zero and no spin-up reaction is
added), so both plants share one set of equations of motion.  A plant without a setup and
without a rig never runs this stepper: its figures stay those of :func:`.dynamics.rk4_steps`.

Within one step the pack's open-circuit voltage is held at the value for the state of charge
at the step's start (the charge moves by parts per million per step); the charge and energy
drawn are integrated with the RK4 weights of the currents at the four stages.

Parameter vector ``pwr`` (float64), indices ``W_*`` of :mod:`.layout`; state vector ``pst``
(in/out, float64), indices ``S_*``; ``spike`` (4) is an extra current in each motor, A (a
faulty ESC); ``free`` (12) is 1 for the states the rig leaves free, 0 for the ones it holds.
"""

from __future__ import annotations

import math

import numpy as np

from . import dynamics as dyn
from .layout import (  # noqa: F401 - the layout is this module's too
    C_BUS_A,
    C_BUS_V,
    C_DUTY,
    C_MOTOR_A,
    N_CUR,
    N_PST,
    N_PWR,
    S_BUS_A,
    S_BUS_V,
    S_CHARGE_C,
    S_ENERGY_J,
    S_MAX_BUS_A,
    S_MAX_MOTOR_A,
    S_MAX_MOTOR_V,
    S_MIN_BUS_V,
    S_MOTOR_A,
    S_MOTOR_V,
    S_PEAK_POWER_W,
    S_POWER_W,
    W_CAP_C,
    W_DRAG,
    W_I0,
    W_I0_RAMP,
    W_KE,
    W_KT,
    W_POWERED,
    W_RM,
    W_RPACK,
    W_TOP,
)
from .signed_kernel import kernel


@kernel("f8(f8[::1], f8[::1], f8)")
def open_circuit_v(soc_pts, ocv_v, soc):
    """The pack's open-circuit voltage at ``soc`` (linear between points, clamped), V."""
    if soc <= soc_pts[0]:
        return ocv_v[0]
    n = soc_pts.shape[0]
    for k in range(1, n):
        if soc <= soc_pts[k]:
            f = (soc - soc_pts[k - 1]) / (soc_pts[k] - soc_pts[k - 1])
            return ocv_v[k - 1] + f * (ocv_v[k] - ocv_v[k - 1])
    return ocv_v[n - 1]


@kernel("void(f8[::1], f8[::1], f8[::1], f8, f8[::1], f8[::1])", inline="always")
def bus(x, cmd, pwr, e_v, spike, cur):
    """Solve the pack and the four motors for their currents at rotor speeds ``x[12:16]``.

    The ESC applies ``d V`` (duty from the command, which is ``d`` times the full-duty speed);
    the winding carries ``(d V - ke Omega) / R`` plus any spike; the ESCs pass power through,
    so the pack delivers ``I = sum d_k i_k`` and ``V = E - R_pack I``, which is linear in V.
    A motor at zero duty floats: no current, not even a spike's.
    """
    ke, rm, rp, top = pwr[W_KE], pwr[W_RM], pwr[W_RPACK], pwr[W_TOP]
    s1 = 0.0
    s2 = 0.0
    for i in range(4):
        d = cmd[i] / top
        d = 0.0 if d < 0.0 else (1.0 if d > 1.0 else d)
        cur[C_DUTY + i] = d
        if d > 0.0:
            s1 += d * (ke * x[12 + i] / rm - spike[i])
            s2 += d * d
    v = (e_v + rp * s1) / (1.0 + rp * s2 / rm)
    total = 0.0
    for i in range(4):
        d = cur[C_DUTY + i]
        if d > 0.0:
            cur[C_MOTOR_A + i] = (d * v - ke * x[12 + i]) / rm + spike[i]
            total += d * cur[C_MOTOR_A + i]
        else:
            cur[C_MOTOR_A + i] = 0.0
    cur[C_BUS_V] = v
    cur[C_BUS_A] = total


@kernel("void(f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], f8, f8[::1], "
      "f8[::1], f8[::1], f8[::1])", inline="always")
def derivative_powered(x, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, dx, cur):
    """dx/dt with the power train driving the rotors and the rig's locked states held.

    Without a power train (``pwr[W_POWERED]`` 0) the rotors follow the plain plant's lag and
    ``cur`` is left untouched.
    """
    dyn.derivative(x, cmd, prm, alloc, spin, ext, dx)
    if pwr[W_POWERED] > 0.5:
        bus(x, cmd, pwr, e_v, spike, cur)
        kt, i0, ramp, drag = pwr[W_KT], pwr[W_I0], pwr[W_I0_RAMP], pwr[W_DRAG]
        jr = prm[dyn.P_JR]
        reaction = 0.0
        for i in range(4):
            om = x[12 + i]
            loss = i0 * min(max(om, 0.0) / ramp, 1.0)
            acc = (kt * (cur[C_MOTOR_A + i] - loss) - drag * om * om) / jr
            if om <= 0.0 and acc < 0.0:
                acc = 0.0        # a coasting rotor stops; nothing here turns it backwards
            dx[12 + i] = acc
            reaction += jr * spin[i] * acc
        # spinning a rotor up turns the body the other way (the plain plant's term, here
        # with the motors' own acceleration)
        dx[5] -= reaction / prm[dyn.P_IZZ]
    for i in range(12):
        dx[i] *= free[i]


@kernel("void(f8[::1], f8[::1])", inline="always")
def _record(cur, pst):
    v, a = cur[C_BUS_V], cur[C_BUS_A]
    pst[S_BUS_V] = v
    pst[S_BUS_A] = a
    pst[S_POWER_W] = v * a
    pst[S_MAX_BUS_A] = max(pst[S_MAX_BUS_A], a)
    pst[S_PEAK_POWER_W] = max(pst[S_PEAK_POWER_W], v * a)
    pst[S_MIN_BUS_V] = min(pst[S_MIN_BUS_V], v)
    for i in range(4):
        ia = cur[C_MOTOR_A + i]
        vm = cur[C_DUTY + i] * v
        pst[S_MOTOR_A + i] = ia
        pst[S_MOTOR_V + i] = vm
        pst[S_MAX_MOTOR_A] = max(pst[S_MAX_MOTOR_A], ia)
        pst[S_MAX_MOTOR_V] = max(pst[S_MAX_MOTOR_V], vm)


@kernel("void(f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], f8[::1], "
      "f8[::1], f8[::1], f8[::1], f8, i8, f8[::1], f8[::1])")
def rk4_steps_powered(x, cmd, prm, alloc, spin, ext, pwr, soc_pts, ocv_v, spike, free, dt_s,
                      n_steps, contact, pst):
    """Advance ``x`` by ``n_steps`` RK4 steps of ``dt_s`` (see :func:`.dynamics.rk4_steps`
    for ``contact``), drawing on the pack of ``pst`` when powered.

    Resting on the ground the rotors still spin up and draw current (one Euler step each: their
    time constant is tens of steps); a powered body leaves the ground once the thrust exceeds
    the weight, from the next step on.  Unpowered, the ground and the flight are exactly those of
    :func:`.dynamics.rk4_steps`.
    """
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    wr = np.empty(4)
    cur = np.zeros(N_CUR)
    powered = pwr[W_POWERED] > 0.5
    tau = prm[dyn.P_TAU]
    instant = not powered and tau <= 0.0
    for _ in range(n_steps):
        e_v = 0.0
        if powered:
            e_v = open_circuit_v(soc_pts, ocv_v, 1.0 - pst[S_CHARGE_C] / pwr[W_CAP_C])
        if instant:
            for i in range(4):
                x[12 + i] = cmd[i]
        if contact[0] > 0.5:
            if powered:
                derivative_powered(x, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, k1,
                                   cur)
                _record(cur, pst)
                for i in range(4):
                    x[12 + i] = max(x[12 + i] + dt_s * k1[12 + i], 0.0)
                pst[S_CHARGE_C] += dt_s * cur[C_BUS_A]
                pst[S_ENERGY_J] += dt_s * cur[C_BUS_A] * cur[C_BUS_V]
            elif not instant:
                for i in range(4):
                    x[12 + i] += (cmd[i] - x[12 + i]) * (1.0 - math.exp(-dt_s / tau))
            dyn.wrench_of(x, alloc, prm, wr)
            if wr[0] <= prm[dyn.P_MASS] * prm[dyn.P_G] + ext[dyn.E_FORCE + 2]:
                continue
            contact[0] = 0.0
            if powered:
                continue          # this step's rotor speed-up and charge are already counted
        derivative_powered(x, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, k1, cur)
        if powered:
            _record(cur, pst)
        a1, p1 = cur[C_BUS_A], cur[C_BUS_A] * cur[C_BUS_V]
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt_s * k1[i]
        derivative_powered(xt, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, k2, cur)
        a2, p2 = cur[C_BUS_A], cur[C_BUS_A] * cur[C_BUS_V]
        for i in range(n):
            xt[i] = x[i] + 0.5 * dt_s * k2[i]
        derivative_powered(xt, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, k3, cur)
        a3, p3 = cur[C_BUS_A], cur[C_BUS_A] * cur[C_BUS_V]
        for i in range(n):
            xt[i] = x[i] + dt_s * k3[i]
        derivative_powered(xt, cmd, prm, alloc, spin, ext, pwr, e_v, spike, free, k4, cur)
        a4, p4 = cur[C_BUS_A], cur[C_BUS_A] * cur[C_BUS_V]
        for i in range(n):
            x[i] += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if powered:
            pst[S_CHARGE_C] += dt_s / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            pst[S_ENERGY_J] += dt_s / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        if x[11] > 0.0:
            dyn._touch_down(x, contact)
