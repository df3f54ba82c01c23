"""Ground-station state observers on the 12-state hover model: fixed-gain Kalman filters for
motion capture (AE353) and the Leuven ``lqe`` case, and the LQR loop's stability margins."""

from .leuven_observer import design_leuven_observer
from .mocap_observer import AE353_MARKERS_FRD_M, design_mocap_observer
from .observer import FixedGainObserver, SteadyStateKf, design_steady_state_kf

__all__ = ["AE353_MARKERS_FRD_M", "FixedGainObserver", "SteadyStateKf", "design_leuven_observer",
           "design_mocap_observer", "design_steady_state_kf"]
