"""Where the drone MCU gets the state it reports: a small interface and its no-sensor stand-in.

The MCU loop asks a *state source* for the latest state once per cycle and adds what only the MCU
knows (seq, its clock, arming and failsafe status, battery).  Two sources exist:
:class:`TruthStateSource` (no sensors, the plant's true state sampled at the sensor rate; for
tests and for flying the link stack apart from estimation errors) and
:class:`~firmware_sim.mcu.estimator_source.EstimatorStateSource` (BNO055 + GNSS + BMP280 through
the navigator's filters, what the real drone reports).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler
from protocol.errors import ConfigError

#: State sources sample before anything else that runs at the same microsecond.
SAMPLE_PRIORITY = -10


@dataclass(frozen=True)
class StateReport:
    """The physical state a source reports (SI units, NED world from the arming point, FRD body).

    Attributes
    ----------
    t_us : int
        When the state was sampled, simulated µs.
    roll_rad, pitch_rad, yaw_rad : float
        Euler ZYX angles, rad.
    p_rad_s, q_rad_s, r_rad_s : float
        Body FRD rates, rad/s.
    u_m_s, v_m_s, w_m_s : float
        Body FRD velocity, m/s.
    x_m, y_m, z_m : float
        NED position, m.
    gnss_fix : bool
        A horizontal position fix is available (status bit 2).
    estimator_ok : bool
        The estimator is healthy (status bit 3).
    """

    t_us: int
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    u_m_s: float
    v_m_s: float
    w_m_s: float
    x_m: float
    y_m: float
    z_m: float
    gnss_fix: bool = True
    estimator_ok: bool = True


_REPORT_FIELDS = tuple(f.name for f in fields(StateReport))


def report_from_values(values) -> StateReport:
    """A :class:`StateReport` from all its field values in field order (``t_us`` first, the
    two flags last), for the once-a-cycle paths: filling the frozen instance's ``__dict__`` at
    once is a fraction of the generated ``__init__``.  The values are taken as given."""
    report = object.__new__(StateReport)
    report.__dict__.update(zip(_REPORT_FIELDS, values, strict=True))
    return report


class StateSource(Protocol):
    """What the drone MCU reads once per cycle, and tells about arming."""

    def read(self, now_us: int) -> StateReport:
        """The newest state sampled at or before ``now_us``."""
        ...

    def ready_to_arm(self, now_us: int) -> bool:
        """Pre-arm check: may the drone arm now (an estimator needs its first fix)?"""
        ...

    def on_arming(self, armed: bool, now_us: int) -> None:
        """The MCU armed (True) or disarmed, failsafe included (False), at ``now_us``."""
        ...


class TruthStateSource:
    """No sensors: the plant's true state, sampled at ``rate_hz`` by a scheduler task.

    The no-sensor source: kept for tests and for flying the link stack apart
    from estimation errors.  It reports ``gnss_fix`` and ``estimator_ok`` as True (truth is
    always available) and positions from the plant's origin, which stands for the arming point.

    Parameters
    ----------
    scheduler : Scheduler
    plant : Plant
    rate_hz : float
        Sampling rate (the BNO055's 100 Hz for the KTH drone).
    """

    def __init__(self, scheduler: Scheduler, plant: Plant, rate_hz: float):
        if not rate_hz > 0:
            raise ConfigError(f"state source rate must be positive, got {rate_hz!r} Hz",
                              source="state source", key="rate_hz")
        self._plant = plant
        self.period_us = max(1, round(1e6 / rate_hz))
        self.samples = 0
        self._latest = self._sample_now(scheduler.now_us())
        scheduler.every(self.period_us, self._on_sample, phase_us=self.period_us,
                        priority=SAMPLE_PRIORITY, name="truth-state-source")

    def _sample_now(self, now_us: int) -> StateReport:
        # Python floats: cheaper to scale and pack each cycle than numpy scalars
        x = self._plant.x[:12].tolist()
        self.samples += 1
        return report_from_values((now_us, *x, True, True))

    def _on_sample(self, now_us: int) -> None:
        self._latest = self._sample_now(now_us)

    def read(self, now_us: int) -> StateReport:
        return self._latest

    def ready_to_arm(self, now_us: int) -> bool:
        return True

    def on_arming(self, armed: bool, now_us: int) -> None:
        """Truth needs no origin: positions stay from the plant's origin."""
