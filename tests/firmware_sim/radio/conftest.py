"""A drone chip writing to a ground chip over one Air, and a way to time a single write()."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_sim.radio import Air, Nrf24Chip, RadioConfig
from firmware_sim.scheduler import Scheduler

ADDRESS = b"QGND1"


class Link:
    """Two chips, the ground one listening on pipe 1 for ``ADDRESS``."""

    def __init__(self, config: RadioConfig | None = None, loss: str = "none", seed: int = 0,
                 rx_config: RadioConfig | None = None):
        self.sched = Scheduler()
        self.air = Air(np.random.default_rng(seed), loss)
        self.tx = Nrf24Chip(self.sched, self.air, config, name="drone")
        self.rx = Nrf24Chip(self.sched, self.air, rx_config or config, name="ground")
        self.tx.open_writing_pipe(ADDRESS)
        self.rx.open_reading_pipe(1, ADDRESS)
        self.rx.start_listening()
        self.sched.run_for(1_000)            # past the receiver's 130 µs settling

    def write(self, payload: bytes) -> tuple[bool, int]:
        """Run one ``write()`` to completion; return its result and how long it blocked (µs)."""
        out = {}

        def proc():
            t0 = self.sched.now_us()
            out["ok"] = yield from self.tx.write(payload)
            out["us"] = self.sched.now_us() - t0

        self.sched.spawn(proc())
        self.sched.run_for(200_000)
        return out["ok"], out["us"]

    def drain_rx(self) -> list[bytes]:
        got = []
        while self.rx.available():
            got.append(self.rx.read())
        return got

    def drain_tx(self) -> list[bytes]:
        got = []
        while self.tx.available():
            got.append(self.tx.read())
        return got


@pytest.fixture
def link() -> Link:
    return Link()


@pytest.fixture
def make_link():
    return Link
