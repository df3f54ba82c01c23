"""The rigid-body plant: compiled RK4 kernels and the scheduler world that owns them."""

from .plant import Plant
from .truth import RigidBodyTruth

__all__ = ["Plant", "RigidBodyTruth"]
