"""Drone-side estimation: the rate filter, the position/velocity Kalman filter and the arming
origin (their offline evaluation is a tool: :mod:`tools.offline_eval`)."""

from .kf_designs import KfDesign, thesis_design, zoh_design
from .nav_origin import NavOrigin, OriginCollector
from .navigator import NavConfig, Navigator
from .position_kf import PositionEstimate, PositionKf, body_velocity_frd
from .rate_filter import RateFilter

__all__ = ["KfDesign", "NavConfig", "NavOrigin", "Navigator", "OriginCollector",
           "PositionEstimate", "PositionKf", "RateFilter", "body_velocity_frd", "thesis_design",
           "zoh_design"]
