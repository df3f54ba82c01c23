"""A TUI backend on the simulation clock: the embedded vehicle in-process, advanced by the test.

Same session, same :class:`~groundstation.tui.backend.SessionDriver` (event log, status line,
quit-now, link cut) as the real-time backend; only the clock differs, so what the app shows is
deterministic for a seed.
"""

from __future__ import annotations

from groundstation.sim.embedded import build_embedded_flight
from groundstation.tui.backend import LinkCut, SessionDriver
from protocol.preset import load_preset

STEP_US = 10_000


class SimBackend:
    """The app's backend interface over :func:`build_embedded_flight` (nRF24 link, kth)."""

    def __init__(self, *, seed: int = 0, preset: str = "kth", recorder=None, script=None,
                 estimator: str = "truth"):
        # the true state by default: these tests pin the UI's numbers to the vehicle's; the
        # estimator's own flights are tested in tests/integration/test_closed_loop_estimator.py
        self.params = load_preset(preset)
        self.scheduler, self.rig, session = build_embedded_flight(
            self.params, seed=seed, recorder=recorder, script=script, estimator=estimator)
        self.cut = LinkCut(session.link.transport)
        session.link.transport = self.cut
        self.session = session
        self.driver = SessionDriver(session, cut=self.cut)
        self.presses = []

    # ------------------------------------------------------------------ the app's interface

    def now_us(self) -> int:
        return self.scheduler.now_us()

    def press(self, key: str):
        result = self.driver.press(key, self.now_us())
        self.presses.append(result)
        return result

    def snapshot(self):
        return self.driver.snapshot(self.now_us())

    def set_link_cut(self, cut: bool) -> None:
        self.driver.set_link_cut(cut, self.now_us())

    def quit_now(self, reason: str = "quit now") -> None:
        self.driver.quit_now(self.now_us(), reason)
        if self.driver.quit_deadline_us is not None:
            self.advance((self.driver.quit_deadline_us - self.now_us()) / 1e6 + 0.01)

    @property
    def done(self) -> bool:
        return self.session.done

    # ------------------------------------------------------------------ the test's handle

    def advance(self, seconds: float) -> None:
        """Run the simulation ``seconds`` further (stops early when the session is over)."""
        end = self.now_us() + round(seconds * 1e6)
        while self.now_us() < end and not self.driver.finished(self.now_us()):
            self.scheduler.run_until(min(self.now_us() + STEP_US, end))
            self.driver.observe(self.now_us())

    def advance_until(self, predicate, timeout_s: float) -> float:
        """Advance until ``predicate(self)`` holds; the simulated seconds it took."""
        start = self.now_us()
        while not predicate(self):
            if self.now_us() - start > timeout_s * 1e6:
                raise AssertionError(f"not within {timeout_s} s of simulated time")
            self.advance(STEP_US / 1e6)
        return (self.now_us() - start) / 1e6

    @property
    def true_alt_m(self) -> float:
        return -float(self.rig.plant.x[11])

    @property
    def drone(self):
        return self.rig.vehicle.drone
