"""Flight records: MAVLink ``.tlog`` telemetry (:mod:`.tlog`, written by :mod:`.recorder` from the
session's events) and a line log of the serial traffic (:mod:`.traffic_log`, kept by the serial
link).  Import the modules themselves: the tlog needs pymavlink, the traffic log does not."""
