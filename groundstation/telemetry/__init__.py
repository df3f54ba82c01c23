"""Flight records: MAVLink ``.tlog`` telemetry and a line log of the serial traffic."""

from .tlog import TelemetryLogger, TlogWriter, read_tlog
from .traffic_log import TrafficLog, parse_traffic_line

__all__ = ["TelemetryLogger", "TlogWriter", "TrafficLog", "parse_traffic_line", "read_tlog"]
