"""A TUI backend on the simulation clock: the embedded vehicle in the test's process.

The flight is built by the same :func:`~groundstation.flight.build_flight` as the flight core's,
its events feed the same :class:`~groundstation.tui.snapshot.FlightView`, and its status is taken
by the same :func:`~groundstation.tui.status.take_status`; only the clock differs (the test
advances it), so what the app shows is deterministic for a seed.
"""

from __future__ import annotations

from groundstation.flight import FlightSpec, build_flight
from groundstation.links.registry import SimVehicle
from groundstation.tui.core import set_link_cut
from groundstation.tui.snapshot import FlightView
from groundstation.tui.status import take_status

STEP_US = 10_000


class SimBackend:
    """The app's backend interface over an embedded nRF24 flight (kth by default)."""

    def __init__(self, *, seed: int = 0, preset: str = "kth", log_path=None, script=None,
                 estimator: str = "truth"):
        # the true state by default: these tests pin the UI's numbers to the vehicle's; the
        # estimator's own flights are tested in tests/integration/test_closed_loop_estimator.py
        self.flight = build_flight(FlightSpec(
            url="embedded:nrf24", preset=preset, sim=SimVehicle(seed=seed, estimator=estimator),
            script=script, log_path=log_path, debug_cut=True))
        self.session = self.flight.session
        self.scheduler = self.flight.clock.scheduler
        self.view = FlightView()
        self.session.subscribe(self.view)
        self.presses = []

    # ------------------------------------------------------------------ the app's interface

    def now_us(self) -> int:
        return self.scheduler.now_us()

    def attach(self, loop, on_update) -> None:
        pass  # the test advances the clock and redraws

    def press(self, key: str):
        result = self.session.press(key, self.now_us())
        self.presses.append(result)
        return result

    def snapshot(self):
        return self.view.snapshot(self._status())

    def set_link_cut(self, cut: bool) -> None:
        set_link_cut(self.flight, cut, self.now_us())

    def quit_now(self, reason: str = "quit now") -> None:
        self.session.quit_now(self.now_us(), reason)
        self.advance(1.0)

    @property
    def done(self) -> bool:
        return self.session.done

    # ------------------------------------------------------------------ the test's handle

    def _status(self):
        cut = self.flight.opened.cut
        return take_status(self.session, self.now_us(), link_cut=cut is not None and cut.cut)

    def advance(self, seconds: float) -> None:
        """Run the simulation ``seconds`` further (stops early when the session is over)."""
        end = self.now_us() + round(seconds * 1e6)
        while self.now_us() < end and not self.session.done:
            self.scheduler.run_until(min(self.now_us() + STEP_US, end))
            self.view.observe(self._status())

    def advance_until(self, predicate, timeout_s: float) -> float:
        """Advance until ``predicate(self)`` holds; the simulated seconds it took."""
        start = self.now_us()
        while not predicate(self):
            if self.now_us() - start > timeout_s * 1e6:
                raise AssertionError(f"not within {timeout_s} s of simulated time")
            self.advance(STEP_US / 1e6)
        return (self.now_us() - start) / 1e6

    @property
    def plant(self):
        return self.flight.opened.vehicle.plant

    @property
    def true_alt_m(self) -> float:
        return -float(self.plant.x[11])

    @property
    def drone(self):
        return self.flight.opened.vehicle.drone
