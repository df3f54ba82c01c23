"""Links between the ground station and a vehicle, and what the ground station knows of them.

``base`` is the seam every link implements (:class:`~.base.VehicleLink`, its typed health), and
``registry`` says which link a URL means.  ``serial_link`` speaks the ground-MCU serial protocol
over any :class:`~protocol.transport.ByteTransport` (``transports`` opens real ones with pyserial),
``serial_health`` turns what the laptop observes of it into figures, and ``cut`` is the debug
switch that cuts a byte link at the laptop.
"""
