"""The Linköping thesis's complementary filter for the car (§4.5), with bias and latency handled.

Heading (eq. 4.7-4.9)::

    psi[k|k-1] = psi[k-1|k-1] + (r[k] - b) Ts                    every chassis sample
    psi[k|k]   = alpha_h psi[k|k-1] + (1 - alpha_h) psi_GNSS[k]   when a GNSS course arrives

Position (eq. 4.10-4.13), with the heading just estimated::

    (x, y)[k|k-1] = (x, y)[k-1|k-1] + v[k] Ts (cos psi[k|k], sin psi[k|k])
    (x, y)[k|k]   = alpha_p (x, y)[k|k-1] + (1 - alpha_p) (x, y)_GNSS[k]  when a fix arrives
    (x, y)[k|k]   = (x, y)[k|k-1]                                      otherwise (eq. 4.13)

so the 10 Hz fixes come out at the 100 Hz rate of the chassis signals.  The extracted text of the
thesis garbles these: the heading blend reads ``psi alpha_h + psi_GNSS (1 - alpha_h)`` and the
position blend is labelled "4.11" in the sentence before eq. 4.12; read against eq. 4.9 and
4.13 (the no-fix cases) both are convex blends with the prediction weighted by alpha, as above.
``x`` is north and ``y`` east (NED), headings clockwise from north; the heading blend is taken
on the wrapped difference, so 359 deg and 1 deg blend to 0, not 180.

Beyond the thesis:

- **Yaw-rate bias** ``b`` (automotive sensors: 0.2-3.75 deg/s, FIELD-NOTES; 1 deg/s unmodelled
  moves the dead-reckoned heading 0.1 deg per fix interval and the track metres per km).  The
  heading innovation ``e = psi_GNSS - psi[k|k-1]`` drives an integrator, ``b -= k_b e`` at each
  fix, making the heading loop proportional-integral; its error dynamics per fix interval T are
  ``[[alpha_h, alpha_h T], [-k_b, 1 - k_b T]]`` (determinant alpha_h).  While the wheels stand
  still the car does not turn, so the yaw-rate reading is the bias itself: it is averaged in
  (``standstill_bias_gain_1_s``) and the heading held.
- **Wheel-speed scale** ``s`` (tyre radius, 1-3 %): ``s += k_s (v_GNSS / v_wheel - s)`` at each
  fix above ``min_scale_speed_m_s``; the speed integrated is ``s v_wheel``.
- **Latency**: fixes are applied at the instant they describe and the steps since are replayed
  (:mod:`.fusion`); with 20 ms latency at 30 m/s that is 0.6 m along the track.
- **Start**: the first usable fix sets the position, and the heading if the car moves fast
  enough for its course to mean something; otherwise the first fix with such a course sets the
  heading and, again, the position (dead reckoned so far on a guessed heading).

Default gains, from ``python -m tools.tune_car_filter --seeds 1 2 3 4 5 6 7 8 9 10`` (ten seeded
120 s drives up to 30 m/s, the default VBOX 3i / ESC sensor model, 20 ms latency; the 100 Hz
estimate against the truth after a 10 s warm-up):

=======  =======  =====  ===========  ===========  =============  ======================
alpha_p  fused m  raw m  fused / raw  worst drive  jitter p99 cm  note
=======  =======  =====  ===========  ===========  =============  ======================
0.95     0.674    1.201  0.55         0.74         7.7
0.98     0.643    1.201  0.53         0.74         3.1
0.99     0.623    1.201  0.51         0.78         1.6            chosen
0.995    0.625    1.201  0.51         0.88         0.8
0.998    0.713    1.201  0.58         1.13         0.4            dead reckoning drifts
=======  =======  =====  ===========  ===========  =============  ======================

(means over the ten drives, alpha_h 0.95, k_b 0.02; the worst drive at 0.99 is one whose slow
GNSS error happened to be 1.6 times its nominal size: the filter cannot take the slow part out,
FIELD-NOTES).  ``alpha_p`` trades the white GNSS error left in the estimate
against the correction step at each fix and against dead-reckoning drift; 0.99 is the best
fused error with a jitter far inside the 5 cm asked for.  ``alpha_h`` (0.8-0.98) and ``k_b``
(0.005-0.05) barely move the position; 0.95 and 0.02 give the lowest heading error (0.043 deg
RMS) and learn a 1.5 deg/s bias to 0.02 deg/s within the drive.  Ignoring the 20 ms latency
costs 11 % of fused error and six times the heading error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from protocol.errors import ConfigError

from .fusion import DelayedFixFilter, FusionStep, GnssObservation, dead_reckon, wrap_pi
from .geodesy import GeodeticOrigin


@dataclass(frozen=True)
class CfGains:
    """The complementary filter's weights and gains.

    Attributes
    ----------
    alpha_heading : float
        alpha_h of eq. 4.8: the weight of the predicted heading at a fix, [0, 1).
    alpha_position : float
        alpha_p of eq. 4.12: the weight of the predicted position at a fix, [0, 1).
    bias_gain_1_s : float
        k_b: yaw-rate bias change per radian of heading innovation at each fix, rad/s per rad.
    scale_gain : float
        k_s: the share of a fix's speed-ratio innovation taken into the wheel-speed scale.
    standstill_bias_gain_1_s : float
        The bias's convergence rate towards the yaw-rate reading while standing still, 1/s.
    min_scale_speed_m_s : float
        Below this wheel speed a fix does not update the scale.
    """

    alpha_heading: float = 0.95
    alpha_position: float = 0.99
    bias_gain_1_s: float = 0.02
    scale_gain: float = 0.05
    standstill_bias_gain_1_s: float = 1.0
    min_scale_speed_m_s: float = 3.0

    def __post_init__(self):
        for name in ("alpha_heading", "alpha_position"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ConfigError(f"{name} must be in [0, 1), got {value!r}")
        for name in ("bias_gain_1_s", "scale_gain", "standstill_bias_gain_1_s"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError(f"{name} must be >= 0")


class _CfState(NamedTuple):
    north_m: float
    east_m: float
    heading_rad: float
    bias_rad_s: float
    scale: float
    heading_known: bool


class CarComplementaryFilter(DelayedFixFilter):
    """The car's state from its CAN measurements (module docstring).

    Feed every measurement in time order with :meth:`update`; ask :meth:`estimate` at any time.

    Parameters
    ----------
    gains : CfGains
    gnss_latency_s : float
        The VBOX's latency (20 ms for a VBOX 3i without IMU integration).
    origin : GeodeticOrigin, optional
        Local NED origin (default: the first usable fix).
    initial_bias_rad_s : float
        The yaw-rate bias to start from (e.g. from the last run).
    **kwargs
        The rest of :class:`~.fusion.DelayedFixFilter`'s parameters.
    """

    def __init__(self, gains: CfGains = CfGains(), *, gnss_latency_s: float = 0.02,
                 origin: GeodeticOrigin | None = None, initial_bias_rad_s: float = 0.0,
                 **kwargs):
        super().__init__(gnss_latency_s=gnss_latency_s, origin=origin, **kwargs)
        self.gains = gains
        self.initial_bias_rad_s = initial_bias_rad_s

    def _initial_state(self, obs: GnssObservation) -> _CfState:
        known = obs.heading_rad is not None
        return _CfState(obs.north_m, obs.east_m, obs.heading_rad if known else 0.0,
                        self.initial_bias_rad_s, 1.0, known)

    def _propagate(self, state: _CfState, step0: FusionStep, step1: FusionStep,
                   dt_s: float) -> _CfState:
        yaw_rate = 0.5 * (step0.yaw_rate_rad_s + step1.yaw_rate_rad_s)
        bias = state.bias_rad_s
        still = self.standstill_speed_m_s
        if step0.speed_m_s <= still and step1.speed_m_s <= still:
            gain = min(1.0, self.gains.standstill_bias_gain_1_s * dt_s)
            return state._replace(bias_rad_s=bias + gain * (yaw_rate - bias))
        north, east, heading = dead_reckon(
            state.north_m, state.east_m, state.heading_rad, yaw_rate - bias,
            state.scale * step0.speed_m_s, state.scale * step1.speed_m_s, dt_s)
        return state._replace(north_m=north, east_m=east, heading_rad=heading)

    def _correct(self, state: _CfState, obs: GnssObservation) -> _CfState:
        g = self.gains
        heading, bias, known = state.heading_rad, state.bias_rad_s, state.heading_known
        if obs.heading_rad is not None:
            if known:
                innovation = wrap_pi(obs.heading_rad - heading)
                heading += (1.0 - g.alpha_heading) * innovation                  # eq. 4.8
                bias -= g.bias_gain_1_s * innovation
            else:
                # the first course worth the name: take it, and the fix, whose dead reckoning
                # so far ran on a guessed heading
                return state._replace(north_m=obs.north_m, east_m=obs.east_m,
                                      heading_rad=obs.heading_rad, heading_known=True)
        scale = state.scale
        if obs.speed_m_s is not None and obs.wheel_speed_m_s >= g.min_scale_speed_m_s:
            scale += g.scale_gain * (obs.speed_m_s / obs.wheel_speed_m_s - scale)
        a = g.alpha_position                                                     # eq. 4.12
        north = a * state.north_m + (1.0 - a) * obs.north_m
        east = a * state.east_m + (1.0 - a) * obs.east_m
        return _CfState(north, east, heading, bias, scale, known)

    def _local(self, state: _CfState, yaw_rate_rad_s: float, speed_m_s: float):
        return (state.north_m, state.east_m, state.heading_rad, state.scale * speed_m_s,
                yaw_rate_rad_s - state.bias_rad_s, state.bias_rad_s)

