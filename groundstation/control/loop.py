"""One ground-station control cycle: decoded state in, PWM command out."""

from __future__ import annotations

import numpy as np

from protocol.preset import VehicleParams
from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample

from .controller import LqrController
from .lqr import LqrDesign
from .reference import Reference, flat_reference


def state_from_sample(sample: StateSample, *, last_xy=(0.0, 0.0)) -> np.ndarray:
    """The 12-state vector of a decoded sample.

    The ascii format carries no x, y; ``last_xy`` fills them (position hold in x, y needs the
    binary format, PROTOCOL.md §2.2).
    """
    x_m = sample.x_m if sample.x_m is not None else last_xy[0]
    y_m = sample.y_m if sample.y_m is not None else last_xy[1]
    return np.array([sample.roll_rad, sample.pitch_rad, sample.yaw_rad, sample.p_rad_s,
                     sample.q_rad_s, sample.r_rad_s, sample.u_m_s, sample.v_m_s, sample.w_m_s,
                     x_m, y_m, sample.z_m])


class ControlLoop:
    """Tracks a trajectory with an LQR; one :meth:`step` per received state.

    Parameters
    ----------
    params : VehicleParams
    design : LqrDesign
    trajectory : object with ``sample(t_s) -> FlatPoint``
        What to fly; time is measured from ``t0_us``.
    t0_us : int
        Ground-station time at which the trajectory starts.
    """

    def __init__(self, params: VehicleParams, design: LqrDesign, trajectory, *, t0_us: int = 0):
        self.params = params
        self.controller = LqrController(design, params)
        self.trajectory = trajectory
        self.t0_us = int(t0_us)
        self.dt_s = 1.0 / params.rates.control_hz
        self.last_reference: Reference | None = None
        self._static = getattr(trajectory, "is_static", False)
        self._static_ref: Reference | None = None

    def reference_at(self, now_us: int) -> Reference:
        if self._static:  # a Hold: the same reference every cycle
            if self._static_ref is None:
                self._static_ref = flat_reference(self.params, self.trajectory.sample(0.0))
            return self._static_ref
        return flat_reference(self.params, self.trajectory.sample((now_us - self.t0_us) / 1e6))

    def step(self, x: np.ndarray, now_us: int, seq: int | None = None) -> PwmCommand:
        """The PWM answer to state ``x`` received at ``now_us``."""
        ref = self.reference_at(now_us)
        self.last_reference = ref
        pwm = self.controller.pwm(x, ref, self.dt_s)
        return PwmCommand(seq=seq, pwm_us=tuple(int(p) for p in pwm))
