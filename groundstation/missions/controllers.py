"""The controllers a mission flies, and where their state comes from.

A mission controller is a gain and a state source:

* the gain is one of the flight builder's designs (``lqr``: discrete LQR; ``lqr-i``: with
  integral action on x, y, z; Leuven §4.1);
* the state is either what the link reports (``sensors = "state"``: "full state vector
  available", the Leuven report's LQR runs) or the estimate of a steady-state Kalman filter fed
  by the preset's sensors (``markers``: the AE353 motion-capture observer; ``outputs``: the Leuven
  ``lqe`` observer on the noisy position and attitude), which is LQG.

The observers' gains are those of :mod:`groundstation.estimation` (designed on the hover
model); between measurements they predict with the rigid body (:mod:`.observer_nl`) or, as
designed, with the hover model.  Either way their velocity states are NED (the hover model's
integrate straight into the position) and the controller is given body velocities.  ``lqg`` is
``lqr-i`` on the observer (Leuven §5 keeps K_Int); ``--controller lqr --sensors
markers`` is the AE353 report's K with its observer L.  :class:`ObserverAutopilot` replaces the
flight's autopilot: on every state the link delivers it first feeds the observer every
measurement that arrived since, with the wrench the vehicle was flying, then runs the flight's
own control loop on the estimate.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.state_packets import StateSample
from protocol.state_vector import ATTITUDE, POS_NED, VEL_BODY

from ..autopilot import Autopilot
from ..control.discretise import zoh
from ..control.linearise import hover_model
from ..estimation.leuven_observer import (
    LEUVEN_R_V,
    design_leuven_observer,
    output_matrix,
)
from ..estimation.mocap_observer import design_mocap_observer
from ..estimation.observer import FixedGainObserver, design_steady_state_kf
from .feedforward import feedforward_loop
from .observer_nl import NonlinearPredictionObserver

SENSOR_CHOICES = ("auto", "state", "markers", "outputs")
#: The process noise of the Leuven observer on its four inputs (squared voltages), (V^2)^2.
#: The case study's R_w = 0.1 I trusts the model so much that a 0.1 kg payload (0.98 N its
#: model does not know) biases the height estimate by decimetres, and our integral action, which
#: integrates the estimate (the case study's integrates the measured output), then holds the
#: vehicle off the 0.08 m spheres; 10 I follows the payload within centimetres (measured:
#: all checkpoints with and without payload) for 5 mm more estimation noise.
LQG_R_W = 10.0 * np.eye(4)
#: Process noise on [fz, tau_x, tau_y, tau_z] for a wrench preset's output observer (N, N*m):
#: the mocap observer's figures.
WRENCH_INPUT_SIGMA = (0.5, 3e-3, 3e-3, 3e-3)


@dataclass(frozen=True)
class MissionController:
    """One ``--controller`` choice: the flight builder's design and whether it is observed."""

    name: str
    design: str
    observed: bool
    description: str


MISSION_CONTROLLERS: dict[str, MissionController] = {
    "lqr": MissionController("lqr", "lqr", False, "discrete LQR"),
    "lqr-i": MissionController("lqr-i", "lqr-i", False, "discrete LQR with integral action"),
    "lqg": MissionController("lqg", "lqr-i", True,
                             "LQR with integral action on a steady-state Kalman filter fed by "
                             "the preset's sensors"),
}


def controller_choice(name: str) -> MissionController:
    try:
        return MISSION_CONTROLLERS[name]
    except KeyError:
        raise ConfigError(f"unknown controller {name!r} (choose from "
                          f"{', '.join(MISSION_CONTROLLERS)})", key="--controller") from None


def resolve_sensors(controller: MissionController, sensors: str, params: VehicleParams) -> str:
    """The state source a controller flies on: ``state``, ``markers`` or ``outputs``."""
    if sensors not in SENSOR_CHOICES:
        raise ConfigError(f"unknown sensors {sensors!r} (choose from "
                          f"{', '.join(SENSOR_CHOICES)})", key="--sensors")
    if sensors == "auto":
        if not controller.observed:
            return "state"
        return "markers" if params.mocap is not None else "outputs"
    if controller.observed and sensors == "state":
        raise ConfigError("lqg estimates the state: it needs --sensors markers or outputs",
                          key="--sensors")
    if sensors == "markers" and params.mocap is None:
        raise ConfigError(f"preset {params.name} has no [mocap] markers", key="--sensors")
    return sensors


@dataclass(frozen=True)
class _ObserverDesign:
    design: object
    x_eq: np.ndarray
    u_eq: np.ndarray
    measure: Callable[[np.ndarray], np.ndarray]
    angle_rows: tuple[int, ...]


@lru_cache(maxsize=16)
def _observer_design(params: VehicleParams, sensors: str) -> _ObserverDesign:
    """Designed once per process for a preset and sensor kind (``dlqe`` costs milliseconds,
    a trial needs only the gain)."""
    model = hover_model(params)
    dt_s = 1.0 / params.rates.control_hz
    if sensors == "markers":
        markers = params.mocap.markers_frd_m
        obs = design_mocap_observer(model, dt_s, markers_frd_m=markers,
                                    sigma_m=params.mocap.sigma_m)
        return _ObserverDesign(obs.design, model.x_eq, model.u_eq, MarkerModel(markers), ())
    c = output_matrix()
    if params.rotors is not None:
        obs = design_leuven_observer(model, params, dt_s, r_w=LQG_R_W)
        design = obs.design
    else:  # a wrench preset: the process noise enters on the wrench itself
        _, bd = zoh(model.A, model.B, dt_s)
        design = design_steady_state_kf(model, dt_s, c, LEUVEN_R_V, bd,
                                        np.diag(np.square(WRENCH_INPUT_SIGMA)))
    return _ObserverDesign(design, model.x_eq, model.u_eq, lambda x: c @ x, (3, 4, 5))


class MarkerModel:
    """:func:`~groundstation.estimation.mocap_observer.marker_measurement` with the marker
    array built once (the observer calls it every cycle)."""

    def __init__(self, markers_frd_m, *, rotate: bool = True):
        self.markers_frd_m = np.array(markers_frd_m, dtype=float)
        self.rotate = rotate

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if not self.rotate:  # the course simulator's markers: they do not turn with the body
            return (x[POS_NED] + self.markers_frd_m).ravel()
        roll, pitch, yaw = x[ATTITUDE].tolist()
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot_t = np.array([cp * cy, cp * sy, -sp,
                          sr * sp * cy - cr * sy, sr * sp * sy + cr * cy, sr * cp,
                          cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp]).reshape(3, 3)
        # ndarray.dot: the very BLAS product of ``@`` at a fraction of its call overhead
        return (x[POS_NED] + self.markers_frd_m.dot(rot_t)).ravel()


class HoverObserver:
    """:class:`FixedGainObserver` (the hover model's predictor) with the controller's view of
    its estimate: its velocity states are NED (they integrate straight into the position), the
    controller's are body FRD."""

    def __init__(self, observer: FixedGainObserver):
        self.observer = observer

    def update(self, measurement, u_applied, now_us: int) -> np.ndarray:
        return self.observer.update(measurement, u_applied, now_us)

    def state12(self) -> np.ndarray:
        x = self.observer.x_hat
        x[VEL_BODY] = ned_to_body(*x[ATTITUDE].tolist(), *x[VEL_BODY].tolist())
        return x

    def velocity_ned(self) -> np.ndarray:
        return self.observer.x_hat[VEL_BODY]


#: How an observer predicts between measurements: the rigid body (default; the hover model
#: goes unstable in a race above about 8 m/s) or the hover model of the design.
PREDICTORS = ("rigid-body", "hover")


def make_observer(params: VehicleParams, sensors: str, state0, predictor: str = "rigid-body",
                  *, rotate_markers: bool = True):
    """A fresh observer for ``sensors`` (``markers`` or ``outputs``) starting at ``state0``:
    ``update(y, u_applied, t_us)`` and ``state12()``.  ``rotate_markers=False``: its
    measurement model knows the course simulator's quirk (the gain stays the one designed for
    markers that turn: with fixed markers the attitude is seen only through the dynamics)."""
    d = _observer_design(params, sensors)
    if sensors == "markers" and not rotate_markers:
        d = dataclasses.replace(d, measure=MarkerModel(params.mocap.markers_frd_m, rotate=False))
    x0 = np.zeros(12) if state0 is None else np.asarray(state0, float)
    if predictor == "hover":
        return HoverObserver(FixedGainObserver(d.design, d.x_eq, d.u_eq, d.measure,
                                               angle_rows=d.angle_rows, x0=x0))
    if predictor != "rigid-body":
        raise ConfigError(f"unknown observer predictor {predictor!r} (choose from "
                          f"{', '.join(PREDICTORS)})", key="--observer")
    return NonlinearPredictionObserver(d.design, params, d.measure, angle_rows=d.angle_rows,
                                       x0=x0)


class ObserverAutopilot(Autopilot):
    """The flight's control loop on an observer's estimate (see the module docstring).

    Parameters
    ----------
    loop : ControlLoop
        The flight's loop (its gain, reference and actuator model).
    pilot : Pilot
    observer : HoverObserver or NonlinearPredictionObserver
        ``update(y, u_applied, t_us)``, ``state12()``.
    inbox : deque
        Where the sensors' measurements arrive (``vector()``, ``t_us``).
    """

    def __init__(self, loop, pilot, observer, inbox, *, velocity_axes: str = "reference"):
        super().__init__(loop, pilot)
        self.observer = observer
        self.inbox = inbox
        self.velocity_axes = velocity_axes
        self.measurements = 0
        #: When the newest measurement fed in was taken: the instant the estimate describes.
        self.estimate_t_us: int | None = None

    def answer(self, sample: StateSample, now_us: int):
        self.last_sample = sample
        inbox = self.inbox
        applied = self.loop.actuators.applied_list
        while inbox:
            m = inbox.popleft()
            self.observer.update(m.vector(), applied, m.t_us)
            self.measurements += 1
            self.estimate_t_us = m.t_us
        x = self.observer.state12()
        self.last_state = x
        command = self.pilot.command(now_us, sample)
        setpoint = self.pilot.setpoint(now_us, x, sample)
        if setpoint is not None and self.velocity_axes == "reference":
            # the controller's state as a list of floats (what it computes with)
            values = x.tolist()
            values[VEL_BODY] = self._ned_velocity_in_reference_axes(setpoint)
            return self.loop.step(values, setpoint, seq=sample.seq, command=command)
        return self.loop.step(x, setpoint, seq=sample.seq, command=command)

    def _ned_velocity_in_reference_axes(self, setpoint) -> list[float]:
        ref = self.loop.reference_for(setpoint)  # cached: the step below reuses it
        return ned_to_body(*ref.x[ATTITUDE].tolist(), *self.observer.velocity_ned().tolist())


def ned_to_body(roll: float, pitch: float, yaw: float, vn: float, ve: float, vd: float
                ) -> list[float]:
    """``R(roll, pitch, yaw)^T v`` in plain floats (it runs every cycle)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [cp * cy * vn + cp * sy * ve - sp * vd,
            (sr * sp * cy - cr * sy) * vn + (sr * sp * sy + cr * cy) * ve + sr * cp * vd,
            (cr * sp * cy + sr * sy) * vn + (cr * sp * sy - sr * cy) * ve + cr * cp * vd]


def install_controller(flight, params: VehicleParams, sensors: str, inbox=None,
                       state0=None, predictor: str = "rigid-body", weights=None, *,
                       rotate_markers: bool = True) -> Autopilot:
    """Replace the flight's autopilot by the mission's: the same design (or one with
    ``weights``, a dict of :func:`~groundstation.control.lqr.design_lqr` weight diagonals),
    predictor and pilot in a :class:`~.feedforward.FeedforwardLoop`, on the link's state
    (``sensors == "state"``) or on an observer fed from ``inbox``, starting at ``state0``."""
    base = flight.session.autopilot
    loop = feedforward_loop(flight, weights)
    if sensors == "state":
        autopilot = Autopilot(loop, base.pilot)
    else:
        autopilot = ObserverAutopilot(loop, base.pilot,
                                      make_observer(params, sensors, state0, predictor,
                                                    rotate_markers=rotate_markers), inbox)
    flight.session.autopilot = autopilot
    return autopilot


class DisturbanceFeedforward:
    """A pilot that also cancels a steady external force it estimates (the captured target's
    pull).

    An LQR about the reference rejects a force only through its errors, and the position error
    it sees is clipped (and its integrator bounded), so a pull that needs 20 degrees of tilt
    leaves the vehicle drifting at the speed where the velocity error balances the tilt.  This
    wrapper estimates the external acceleration as the NED velocity's rate less what the
    applied thrust, gravity and drag explain, low-passed over ``tau_s``, and takes it off the
    setpoint's acceleration, so the reference itself tilts against the pull.

    Parameters
    ----------
    pilot : Pilot
    params : VehicleParams
    loop : ControlLoop
        Its actuator model gives the wrench being applied.
    tau_s : float
        The estimate's time constant, s.
    limit_m_s2 : float
        The estimate is bounded to this, m/s^2.
    """

    def __init__(self, pilot, params: VehicleParams, loop, *, tau_s: float = 0.5,
                 limit_m_s2: float = 6.0):
        self.pilot = pilot
        self.loop = loop
        self.estimate_m_s2 = np.zeros(3)
        self._params = params
        self._tau_s = tau_s
        self._limit = limit_m_s2
        self._last: tuple[int, np.ndarray] | None = None

    def __getattr__(self, name):  # mode, finished, settled, command ... of the pilot
        return getattr(self.pilot, name)

    @property
    def reference(self):
        return self.pilot.reference

    def setpoint(self, now_us: int, x, sample):
        self._update(now_us, np.asarray(x, float))
        point = self.pilot.setpoint(now_us, x, sample)
        if point is None:
            return None
        return dataclasses.replace(point, acc_ned_m_s2=point.acc_ned_m_s2 - self.estimate_m_s2)

    def _update(self, now_us: int, x: np.ndarray) -> None:
        roll, pitch, yaw = x[ATTITUDE].tolist()
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot = np.array([[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
                        [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
                        [-sp, sr * cp, cr * cp]])
        v_ned = rot @ x[VEL_BODY]
        last, self._last = self._last, (now_us, v_ned)
        if last is None or now_us <= last[0]:
            return
        dt = (now_us - last[0]) / 1e6
        p = self._params
        fz = float(self.loop.actuators.applied[0])
        model = -rot[:, 2] * fz / p.mass_kg - np.asarray(p.drag_linear_n_s_m) * v_ned / p.mass_kg
        model[2] += p.gravity_m_s2
        raw = (v_ned - last[1]) / dt - model
        alpha = dt / (self._tau_s + dt)
        est = self.estimate_m_s2 + alpha * (raw - self.estimate_m_s2)
        norm = float(np.linalg.norm(est))
        self.estimate_m_s2 = est * (self._limit / norm) if norm > self._limit else est
