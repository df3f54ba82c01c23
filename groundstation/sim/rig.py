"""The embedded Arduino vehicle and the ground station's serial link, on one scheduler.

The vehicle (plant, drone MCU, nRF24 air, ground MCU, USB serial line) is assembled by
``firmware_sim.vehicle.ArduinoVehicle``; this module only connects its laptop end to a
:class:`~groundstation.links.serial_link.SerialLink` and drives ``poll`` on the simulated clock:
once whenever bytes land (the serial line's arrival signal) and every ``TIMER_POLL_US`` for the
link's own timers (LINK LOST, heartbeats).  The bytes are exactly those a real USB port carries.
"""

from __future__ import annotations

from collections.abc import Callable

from firmware_sim.scheduler import Scheduler
from firmware_sim.vehicle import ArduinoVehicle
from protocol.preset import VehicleParams

TIMER_POLL_US = 5_000


class SerialRig:
    """An embedded vehicle plus a poll-driven ground-station link over its serial line.

    Parameters
    ----------
    scheduler : Scheduler
    vehicle : ArduinoVehicle or IdealSerialVehicle
        Anything with a laptop end ``host`` (a ByteTransport with an ``arrival`` signal) and a
        ``plant``.
    make_link : callable
        ``make_link(transport) -> object with poll(now_us)``: builds the ground-station side on
        the vehicle's laptop end (a SerialLink, or a FlightSession around one).
    """

    def __init__(self, scheduler: Scheduler, vehicle, make_link: Callable[[object], object]):
        self.scheduler = scheduler
        self.vehicle = vehicle
        self.link = make_link(vehicle.host)
        self._poll = self.link.poll
        scheduler.spawn(self._on_arrival(), priority=5, name="gs-serial-rx")
        scheduler.every(TIMER_POLL_US, self._poll, priority=6, name="gs-serial-timers")

    def _on_arrival(self):
        host = self.vehicle.host
        while True:
            yield host.arrival
            self._poll(self.scheduler.now_us())

    @property
    def plant(self):
        return self.vehicle.plant

    @property
    def last_pwm_us(self) -> tuple[int, ...]:
        pwm = self.vehicle.esc_pwm_us
        if pwm is not None:
            return tuple(pwm)
        # before the first command arrives the ESCs hold what the plant started with
        plant = self.vehicle.plant
        if plant.actuation.mixer is None:
            return tuple(plant.actuation.pwm_from_wrench(plant.cmd)[0].tolist())
        return tuple(plant.actuation.pwm_from_omega(plant.cmd).tolist())


def build_vehicle(scheduler: Scheduler, params: VehicleParams, *, fmt: str, data_rate: str,
                  loss: str, seed: int, failsafe_timeout_s: float, serial_garble: float,
                  state12=None, airborne: bool = False, baud: int = 115_200,
                  estimator: str = "truth", rate_cutoff_hz: float | None = None
                  ) -> ArduinoVehicle:
    """The embedded Arduino vehicle with the scenario's options (one place to change them)."""
    extra = {} if rate_cutoff_hz is None else {"rate_cutoff_hz": rate_cutoff_hz}
    return ArduinoVehicle(scheduler, params, fmt=fmt, data_rate=data_rate, loss=loss, seed=seed,
                          failsafe_timeout_s=failsafe_timeout_s, baud=baud,
                          serial_byte_error_rate=serial_garble, state12=state12,
                          airborne=airborne, estimator=estimator, **extra)
