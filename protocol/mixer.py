"""Mixer and ESC map: wrench <-> rotor speed squared <-> ESC pulse.

The allocation matrix maps the four rotor speeds squared to the body wrench
``[fz, tau_x, tau_y, tau_z]`` (KTH thesis eq. 10, Linköping eq. 2.7): ``fz`` is the total thrust
along body -z (up), torques are about the FRD axes.  Its inverse is what the ground station needs
to turn an LQR wrench into motor commands; the KTH simulation showed what a naive inverse does near
the limits (rotors asked for negative Omega^2), so :meth:`Mixer.allocate` never asks any rotor
for less than zero or more than its maximum, giving up yaw first, then collective thrust, then
roll/pitch authority.

For a wrench-input preset (AE353) the four "ESC" channels carry the wrench itself: channel 0 is
thrust (1000 µs = 0 N ... 2000 µs = fz_max), channels 1-3 are torques (1500 µs = 0,
1000/2000 µs = -/+ tau_max).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from .preset import VehicleParams


def allocation_matrix(params: VehicleParams) -> np.ndarray:
    """(4, 4) matrix M with ``wrench = M @ omega_sq`` for a rotor preset."""
    rotors = params.rotors
    xy = rotors.positions_frd_m()
    b, d = rotors.thrust_coeff, rotors.torque_coeff
    # A rotor at (x, y) pushing up (-z) with thrust T gives tau = r x F = (-y T, x T, 0);
    # a cw rotor (seen from above) drags the body ccw, i.e. about -z in FRD.
    return np.vstack([
        np.full(4, b),
        -xy[:, 1] * b,
        xy[:, 0] * b,
        -rotors.spin_signs() * d,
    ])


class Mixer:
    """Allocation and its saturating inverse for one rotor preset.

    Parameters
    ----------
    params : VehicleParams
        A preset with ``[rotors]`` and ``[motors]``.
    """

    def __init__(self, params: VehicleParams):
        self.matrix = allocation_matrix(params)
        self.inverse = np.linalg.inv(self.matrix)
        top = params.motors.omega_max_rad_s * params.motors.gain
        self.omega_sq_max = top * top
        self._yaw_col = self.inverse[:, 3].copy()
        self._thrust_col = self.inverse[:, 0].copy()

    def wrench(self, omega_sq) -> np.ndarray:
        """Body wrench ``[fz_n, tau_x_nm, tau_y_nm, tau_z_nm]`` from rotor speeds squared."""
        return self.matrix @ np.asarray(omega_sq, dtype=float)

    def allocate(self, wrench) -> tuple[np.ndarray, bool]:
        """Rotor speeds squared (rad^2/s^2) closest to ``wrench`` within [0, omega_sq_max].

        Returns
        -------
        omega_sq : ndarray (4,)
        saturated : bool
            True when the wrench could not be met exactly.
        """
        omega_sq, _, saturated = self.allocate_values(wrench)
        return omega_sq, saturated

    def allocate_values(self, wrench) -> tuple[np.ndarray, list[float], bool]:
        """:meth:`allocate`, with the rotor speeds squared also as a list of floats (what the
        per-cycle pulse computation reads)."""
        w = np.asarray(wrench, dtype=float)
        full = self.inverse.dot(w)  # the very BLAS product of ``@``, half its call overhead
        values = full.tolist()
        least, most = _min_max(values)
        if least >= 0.0 and most <= self.omega_sq_max:
            return full, values, False
        omega_sq = self._saturate(w, full)
        return omega_sq, omega_sq.tolist(), True

    def _saturate(self, w: np.ndarray, full: np.ndarray) -> np.ndarray:
        """The allocation within [0, omega_sq_max] when ``full`` (the exact one) is not."""
        lo, hi = 0.0, self.omega_sq_max
        # 1. drop as little yaw as needed
        no_yaw = full - self._yaw_col * w[3]
        if no_yaw.min() >= lo and no_yaw.max() <= hi:
            k = _largest_fraction(no_yaw, self._yaw_col * w[3], lo, hi)
            # clip only removes round-off here (k already keeps every rotor inside)
            return np.clip(no_yaw + k * self._yaw_col * w[3], lo, hi)
        # 2. shift collective thrust to fit roll/pitch; 3. scale roll/pitch if the spread is too big
        spread = no_yaw.max() - no_yaw.min()
        if spread > hi - lo:
            mean = no_yaw.mean()
            no_yaw = mean + (no_yaw - mean) * ((hi - lo) / spread)
        ones = self._thrust_col / self._thrust_col[0]   # equal increment on every rotor
        if no_yaw.min() < lo:
            no_yaw = no_yaw + ones * (lo - no_yaw.min())
        if no_yaw.max() > hi:
            no_yaw = no_yaw - ones * (no_yaw.max() - hi)
        return np.clip(no_yaw, lo, hi)


def _min_max(values: list[float]) -> tuple[float, float]:
    """``(min(values), max(values))`` by the builtins' very comparisons (the first NaN-free
    answer is the same), in one pass and without their call overhead (every cycle)."""
    least = most = values[0]
    for v in values:
        if v < least:
            least = v
        if v > most:
            most = v
    return least, most


def clamp(value: float, lo: float, hi: float) -> float:
    """``min(max(value, lo), hi)`` by the builtins' very comparisons, a fraction of their
    cost (the per-cycle pulse maps call it)."""
    value = lo if lo > value else value
    return hi if hi < value else value


def clip_like_array_bounds(value: float, lo: float, hi: float) -> float:
    """``np.clip(value, lo_array, hi_array)`` for one element, signed zeros included: with
    array bounds numpy's clip takes the bound when the value equals it (-0.0 clipped to
    [0.0, hi] is 0.0), unlike :func:`clamp` (and numpy's clip with scalar bounds), which keep
    the value; a NaN stays NaN.  ``lo < hi``."""
    value = lo if lo >= value else value
    return hi if hi <= value else value


def _largest_fraction(base: np.ndarray, delta: np.ndarray, lo: float, hi: float) -> float:
    """Largest k in [0, 1] with lo <= base + k * delta <= hi (base already inside)."""
    k = 1.0
    for b, dv in zip(base, delta, strict=True):
        if dv > 0 and b + dv > hi:
            k = min(k, (hi - b) / dv)
        elif dv < 0 and b + dv < lo:
            k = min(k, (lo - b) / dv)
    return max(0.0, k)


class Actuation:
    """Wrench -> ESC pulses (ground station) and pulses -> actuator command (vehicle).

    The actuator command is what the plant takes; each kind of preset has its own class
    (:class:`RotorActuation`, :class:`WrenchActuation`), built by :func:`actuation_for`.

    Attributes
    ----------
    params : VehicleParams
    pwm_min_us, pwm_max_us : int
        The ESC pulse range, µs.
    """

    def __init__(self, params: VehicleParams, pwm_min_us: int, pwm_max_us: int):
        self.params = params
        self.pwm_min_us, self.pwm_max_us = pwm_min_us, pwm_max_us
        self._span_us = pwm_max_us - pwm_min_us

    @property
    def hover_wrench(self) -> np.ndarray:
        return np.array([self.params.weight_n, 0.0, 0.0, 0.0])

    def pwm_from_wrench(self, wrench) -> tuple[np.ndarray, bool]:
        """ESC pulses (int µs) realising ``wrench`` as closely as the limits allow."""
        pwm, _, saturated = self.realise(wrench)
        return np.asarray(pwm), saturated

    def realise(self, wrench) -> tuple[tuple[int, ...], np.ndarray, bool]:
        """(pulses as a tuple of int µs, the wrench they produce once the motors settle,
        saturated).

        The produced wrench is the saturated allocation's (the ESC's 1 µs rounding, < 0.2 % of
        a rotor's thrust, is left out): what a controller that models its actuators needs.
        """
        raise NotImplementedError

    def command_from_pwm(self, pwm_us) -> np.ndarray:
        """What the ESCs make of the pulses: the actuator command."""
        return np.array(self.command_list_from_pwm(pwm_us))

    def command_list_from_pwm(self, pwm_us) -> list[float]:
        """:meth:`command_from_pwm` as a list (the plant applies it every cycle)."""
        raise NotImplementedError

    def pwm_from_command(self, command) -> tuple[int, ...]:
        """The ESC pulses (int µs) that command ``command``: the inverse of
        :meth:`command_from_pwm`, clamped to the ESC range."""
        raise NotImplementedError

    def command_from_wrench(self, wrench) -> np.ndarray:
        """The actuator command that produces ``wrench`` once the motors settle."""
        raise NotImplementedError

    def wrench_from_command(self, command) -> np.ndarray:
        """Steady-state wrench of an actuator command (after the motors have settled)."""
        raise NotImplementedError

    def motors_off_pwm(self) -> np.ndarray:
        """The pulses that mean "no thrust" (failsafe, disarmed)."""
        raise NotImplementedError


class RotorActuation(Actuation):
    """A rotor preset: the actuator command is the commanded rotor speeds, rad/s, linear in
    the ESC pulse; a wrench is allocated to the rotors by :class:`Mixer`.

    Attributes
    ----------
    mixer : Mixer
    """

    def __init__(self, params: VehicleParams):
        m = params.motors
        super().__init__(params, m.pwm_min_us, m.pwm_max_us)
        self.mixer = Mixer(params)
        self._top_rad_s = m.omega_max_rad_s * m.gain

    def realise(self, wrench) -> tuple[tuple[int, ...], np.ndarray, bool]:
        omega_sq, values, saturated = self.mixer.allocate_values(wrench)
        top, lo, span, sqrt = self._top_rad_s, self.pwm_min_us, self._span_us, math.sqrt
        # scalar code: the control loop calls this every cycle
        pulses = []
        for v in values:
            # min(max(f, 0.0), 1.0) by the builtins' very comparisons, without their calls
            f = sqrt(v) / top
            f = 0.0 if 0.0 > f else f
            pulses.append(round(lo + (1.0 if 1.0 < f else f) * span))
        pwm = tuple(pulses)
        produced = self.mixer.matrix @ omega_sq if saturated else np.asarray(wrench, float)
        return pwm, produced, saturated

    def pwm_from_command(self, command) -> tuple[int, ...]:
        # scalar code: four elements are far cheaper as floats than as numpy calls (hot loop)
        top, lo, span = self._top_rad_s, self.pwm_min_us, self._span_us
        return tuple([round(lo + clamp(om / top, 0.0, 1.0) * span) for om in command])

    def command_list_from_pwm(self, pwm_us) -> list[float]:
        lo, hi, span, top = self.pwm_min_us, self.pwm_max_us, self._span_us, self._top_rad_s
        command = []
        for p in pwm_us:
            # min(max(v, lo), hi) by the builtins' very comparisons (the plant applies this
            # every cycle)
            v = float(p)
            v = lo if lo > v else v
            command.append(((hi if hi < v else v) - lo) / span * top)
        return command

    def command_from_wrench(self, wrench) -> np.ndarray:
        """Rotor speeds (rad/s) of the allocation: no rotor below zero or above its top."""
        omega_sq, _ = self.mixer.allocate(np.asarray(wrench, dtype=float))
        return np.sqrt(omega_sq)

    def wrench_from_command(self, command) -> np.ndarray:
        omega = np.asarray(command, dtype=float)
        return self.mixer.wrench(omega * omega)

    def motors_off_pwm(self) -> np.ndarray:
        return np.full(4, self.pwm_min_us)


class WrenchActuation(Actuation):
    """A wrench-input preset: the actuator command is the wrench itself; channel 0 is thrust
    (1000 µs = 0 N ... 2000 µs = fz_max), channels 1-3 are torques (1500 µs = 0,
    1000/2000 µs = -/+ tau_max)."""

    def __init__(self, params: VehicleParams):
        super().__init__(params, 1000, 2000)
        lim = params.wrench
        self._wrench_max = np.array([lim.fz_max_n] + [lim.tau_max_nm] * 3)
        self._lo = np.array([0.0, -1.0, -1.0, -1.0]) * self._wrench_max
        self._lo_list, self._hi_list = self._lo.tolist(), self._wrench_max.tolist()

    def realise(self, wrench) -> tuple[tuple[int, ...], np.ndarray, bool]:
        # scalar code: the control loop calls this every cycle (the array form below is the
        # reference it keeps bit for bit, and what a NaN, which round() refuses, goes through)
        if type(wrench) is list:
            values = wrench
        else:
            values = wrench.tolist() if type(wrench) is np.ndarray else [float(v) for v in wrench]
        clipped = [clip_like_array_bounds(v, lo, hi)
                   for v, lo, hi in zip(values, self._lo_list, self._hi_list, strict=True)]
        c0, c1, c2, c3 = clipped
        if c0 != c0 or c1 != c1 or c2 != c2 or c3 != c3:
            return self.realise_array(wrench)
        w0, w1, w2, w3 = self._hi_list
        lo_us, span = self.pwm_min_us, self._span_us
        pwm = (round(lo_us + c0 / w0 * span), round(lo_us + (0.5 + 0.5 * c1 / w1) * span),
               round(lo_us + (0.5 + 0.5 * c2 / w2) * span),
               round(lo_us + (0.5 + 0.5 * c3 / w3) * span))
        return pwm, np.array(clipped), clipped != values

    def realise_array(self, wrench) -> tuple[tuple[int, ...], np.ndarray, bool]:
        """:meth:`realise` in numpy (what the scalar code must equal)."""
        w = np.asarray(wrench, dtype=float)
        clipped = np.clip(w, self._lo, self._wrench_max)
        frac = np.empty(4)
        frac[0] = clipped[0] / self._wrench_max[0]
        frac[1:] = 0.5 + 0.5 * clipped[1:] / self._wrench_max[1:]
        pwm = tuple(np.rint(self.pwm_min_us + frac * self._span_us).astype(int).tolist())
        return pwm, clipped, bool(np.any(clipped != w))

    def pwm_from_command(self, command) -> tuple[int, ...]:
        pwm, _, _ = self.realise(command)
        return pwm

    def command_list_from_pwm(self, pwm_us) -> list[float]:
        lo, hi, span = self.pwm_min_us, self.pwm_max_us, self._span_us
        frac = []
        for p in pwm_us:
            # clamp(float(p), lo, hi), inline: the plant applies this every cycle
            v = float(p)
            v = lo if lo > v else v
            frac.append(((hi if hi < v else v) - lo) / span)
        f0, f1, f2, f3 = frac
        w0, w1, w2, w3 = self._hi_list
        return [f0 * w0, (2.0 * f1 - 1.0) * w1, (2.0 * f2 - 1.0) * w2, (2.0 * f3 - 1.0) * w3]

    def command_from_wrench(self, wrench) -> np.ndarray:
        """The wrench itself: the plant applies the command it is given."""
        return np.asarray(wrench, dtype=float).copy()

    def wrench_from_command(self, command) -> np.ndarray:
        return np.asarray(command, dtype=float).copy()

    def motors_off_pwm(self) -> np.ndarray:
        return np.array([self.pwm_min_us] + [(self.pwm_min_us + self.pwm_max_us) // 2] * 3)


#: The actuation of each kind of preset (:attr:`VehicleParams.actuation`).
ACTUATIONS: Mapping[str, type[Actuation]] = MappingProxyType({
    "rotors": RotorActuation,
    "wrench": WrenchActuation,
})


def actuation_for(params: VehicleParams) -> Actuation:
    """The actuation of the preset's kind (rotor speeds or wrench inputs; rotors driven by a
    modelled power train invert that model, :mod:`protocol.power_actuation`)."""
    if params.power is not None:
        from .power_actuation import PoweredRotorActuation  # it builds on this module

        return PoweredRotorActuation(params)
    return ACTUATIONS[params.actuation](params)
