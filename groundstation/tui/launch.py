"""The TUI's flight: the flight core process started for a :class:`FlightSpec`, the app over it.

``quadgs fly`` (and plain ``quadgs``) builds the spec (by default the embedded simulated drone as
a child process, the ``pty:`` link: a ``quadsim --pty`` child flown over its pty exactly as
hardware would be; ``--serial PORT|URL`` flies a real ground MCU) and calls :func:`fly_in_tui`.
The flight itself runs in the flight core process (:mod:`groundstation.tui.core`, via
:class:`~groundstation.tui.backend.CoreBackend`); this process only draws and forwards keys.

Every flight is recorded: ``--log FILE.tlog`` (default ``runs/<time>.tlog``), the link's traffic
log beside it (``FILE.serial.log``), quadsim's summary (``FILE.quadsim.log``) and the core's own
stderr (``FILE.core.log``).  However the app ends (Esc, Ctrl+C, a closed terminal, an exception)
the core is asked to stop safely, its result is collected and every process is reaped.
"""

from __future__ import annotations

import os
from pathlib import Path

from protocol.errors import ConfigError

from ..flight import FlightSpec
from .backend import CoreBackend


def start_backend(spec: FlightSpec) -> CoreBackend:
    """Start the flight core for ``spec`` (``spec.log_path`` set) and wait until it flies.

    Raises
    ------
    ConfigError
        A log that cannot be written, a vehicle that does not start, a port that does not
        open (nothing is left running, and no empty log: see :func:`_remove_empty_logs`).
    """
    log = spec.log_path
    new_dirs = [d for d in (log.parent, *log.parent.parents) if not d.exists()]
    existing = set(_flight_files(log))
    try:
        log.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the log folder ({exc.strerror})",
                          source=str(log.parent)) from None
    backend = CoreBackend(spec, log_path=log.with_name(f"{log.stem}.core.log"))
    try:
        backend.start()
    except ConfigError:
        _remove_empty_logs(log, existing, new_dirs)
        raise
    return backend


def _flight_files(log: Path) -> list[Path]:
    """The flight's log files now: ``FLIGHT.tlog`` and every ``FLIGHT.*`` beside it."""
    try:
        return [p for p in log.parent.iterdir() if p.name.startswith(f"{log.stem}.")]
    except OSError:
        return []


def _remove_empty_logs(log: Path, existing: set[Path], new_dirs: list[Path]) -> None:
    """A flight that was refused leaves nothing behind: the empty logs its start opened (a
    log with something in it, such as the vehicle's error, stays), then the folders made for
    them if they are empty."""
    for path in _flight_files(log):
        try:
            if path not in existing and path.stat().st_size == 0:
                path.unlink()
        except OSError:
            pass
    for folder in new_dirs:  # deepest first
        try:
            folder.rmdir()
        except OSError:
            break


#: How much the screen's process lowers its own scheduling priority once the flight core (and
#: the vehicle it started) run: a redraw that competes with them for a core waits instead.
SCREEN_NICENESS = 10


def _yield_to_the_flight() -> None:
    """Lower this process's priority (never needs privileges), not the flight core's."""
    try:
        os.nice(SCREEN_NICENESS)
    except OSError:
        pass  # a platform without nice: the screen keeps its priority


def fly_in_tui(spec: FlightSpec) -> CoreBackend:
    """Fly ``spec`` in the TUI until the app ends; the closed backend (its ``result`` and
    ``error``)."""
    from .app import GroundStationApp

    backend = start_backend(spec)
    _yield_to_the_flight()
    app = GroundStationApp(backend, vehicle_label=f"{backend.label}  log {spec.log_path}",
                           handle_signals=True, rig=spec.sim.rig if spec.sim else None)
    try:
        app.run()
    finally:
        backend.close("interrupted")
    return backend
