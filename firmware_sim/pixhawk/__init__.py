"""The Pixhawk-class MAVLink vehicle: the Linköping thesis's filming drone.

:class:`PixhawkVehicle` assembles it (plant, estimate, cascade PID, commander, GCS-loss
failsafe, FeiYu Mini 3D gimbal, MAVLink endpoint); :attr:`PixhawkVehicle.host` is the ground
station's end of its datagram link.
"""

from .cascade import FAST, SLOW, SPEED_MODES, CascadeController, CascadeGains, VelocityGains
from .commander import MavResult
from .datagram import DatagramEndpoint, DatagramPipe
from .estimator import EstimateNoise
from .messages import FlightMode
from .vehicle import DEFAULT_EPOCH_UNIX_US, PixhawkVehicle

__all__ = ["FAST", "SLOW", "SPEED_MODES", "CascadeController", "CascadeGains", "VelocityGains",
           "MavResult", "DatagramEndpoint", "DatagramPipe", "EstimateNoise", "FlightMode",
           "DEFAULT_EPOCH_UNIX_US", "PixhawkVehicle"]
