"""The ground station's screen: a textual app over a flight backend.

The app never runs the flight.  It forwards key presses to the backend (``press``), redraws the
panels from the backend's immutable snapshots at :data:`REFRESH_HZ`, and ends when the session is
done.  Keys are exactly :mod:`groundstation.teleop.keymap` (KTH thesis Table 7 plus T, K, Esc);
each press steps the reference, a held key (terminal autorepeat) ramps it.  Esc lands first and
ends when landed; a second Esc, or Ctrl+C, kills the motors and ends at once.  F9 is a debug key
that cuts the link at the laptop (see :class:`~groundstation.tui.backend.LinkCut`).

A backend is anything with ``press(key)``, ``snapshot() -> FlightSnapshot``,
``quit_now(reason)``, ``set_link_cut(bool)`` and ``attach(loop, on_update)``: the flight core
process (:class:`~groundstation.tui.backend.CoreBackend`, which reads its messages on the app's
event loop and asks for a redraw when events arrive), or a test's backend on a simulated clock.
The status line comes from the snapshot, so a key's answer shows as soon as the flight has it.
"""

from __future__ import annotations

import asyncio
import signal

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import Static

from ..teleop.keymap import KEYMAP
from .panels import (
    KEY_HELP,
    Panel,
    render_attitude,
    render_events,
    render_header,
    render_link,
    render_motors,
    render_position,
    render_status,
    track_panel_render,
)
from .snapshot import FlightSnapshot

#: Panel refresh rate: 10 Hz costs a fraction of a core and reads smoothly (FIELD-NOTES: keep
#: 10-20 Hz).
REFRESH_HZ = 10.0

#: textual key names per pilot key (upper case too: a pilot with Caps Lock still flies).
_TEXTUAL_KEYS = {"space": "space", "esc": "escape", "up": "up", "down": "down", "left": "left",
                 "right": "right"}


def _pilot_bindings() -> list[Binding]:
    out = []
    for name in KEYMAP:
        keys = _TEXTUAL_KEYS.get(name, f"{name},{name.upper()}")
        out.append(Binding(keys, f"pilot('{name}')", name, show=False, priority=True))
    return out


class GroundStationApp(App):
    """Panels over a flight backend (see the module docstring).

    Parameters
    ----------
    backend
        The flight (see the module docstring).
    vehicle_label : str
        What is being flown, for the header.
    refresh_hz : float or None
        Redraw rate; None: only when :meth:`refresh_panels` is called (deterministic tests).
    handle_signals : bool
        SIGHUP/SIGTERM/SIGINT end the flight safely (a closed terminal); the real run sets it.
    rig : str or None
        The free axis when the vehicle sits on the tuning rig (shown in the header).

    Attributes
    ----------
    last_snapshot : FlightSnapshot or None
        What the panels show now.
    """

    CSS = """
    Screen { layout: vertical; }
    #header { height: 1; }
    #top { height: 10; }
    #middle { height: 1fr; }
    Panel { border: round $primary; padding: 0 1; height: 100%; text-wrap: nowrap;
            text-overflow: ellipsis; }
    #attitude, #position, #motors { width: 1fr; }
    #link { width: 34; }
    #track { width: 1fr; }
    #events { width: 1fr; }
    #status { height: 1; }
    #keys { height: 2; color: $text-muted; }
    """
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [
        *_pilot_bindings(),
        Binding("ctrl+c", "quit_now('Ctrl+C')", "stop now", show=False, priority=True),
        Binding("ctrl+q", "quit_now('Ctrl+Q')", "stop now", show=False, priority=True),
        Binding("f9", "toggle_cut", "debug: cut the link", show=False, priority=True),
    ]

    def __init__(self, backend, *, vehicle_label: str = "",
                 refresh_hz: float | None = REFRESH_HZ, handle_signals: bool = False,
                 rig: str | None = None):
        super().__init__()
        self.backend = backend
        self.vehicle_label = vehicle_label
        self.rig = rig
        self.refresh_hz = refresh_hz
        self.handle_signals = handle_signals
        self.last_snapshot: FlightSnapshot | None = None
        self.refreshes = 0
        self._esc_pressed = False
        self._exiting = False

    def compose(self) -> ComposeResult:
        yield Static(id="header")
        with Horizontal(id="top"):
            yield Panel("attitude", lambda s, w, h: render_attitude(s), id="attitude")
            yield Panel("position / velocity: est vs ref",
                        lambda s, w, h: render_position(s), id="position")
            yield Panel("motors", lambda s, w, h: render_motors(s, w), id="motors")
        with Horizontal(id="middle"):
            yield Panel("link", lambda s, w, h: render_link(s), id="link")
            yield Panel("track (top-down)", track_panel_render, id="track")
            yield Panel("events", lambda s, w, h: render_events(s, h), id="events")
        yield Static(id="status")
        yield Static(KEY_HELP, id="keys")

    def on_mount(self) -> None:
        # widget references cached once: query_one() in a timer can fail at teardown
        self._header = self.query_one("#header", Static)
        self._status = self.query_one("#status", Static)
        self._panels = list(self.query(Panel))
        if self.refresh_hz:
            self.set_interval(1.0 / self.refresh_hz, self.refresh_panels)
        loop = asyncio.get_running_loop()
        self.backend.attach(loop, self.refresh_panels)
        if self.handle_signals:
            for sig in (signal.SIGHUP, signal.SIGTERM, signal.SIGINT):
                loop.add_signal_handler(sig, self._on_signal, sig)
        self.refresh_panels()

    # ------------------------------------------------------------------ drawing

    def refresh_panels(self) -> None:
        """Redraw everything from a fresh snapshot; exit once the session is done."""
        snap = self.backend.snapshot()
        self.last_snapshot = snap
        self.refreshes += 1
        self._header.update(render_header(snap, self.vehicle_label, self.rig))
        for panel in self._panels:
            panel.show(snap)
        self._status.update(render_status(snap))
        if snap.done and not self._exiting:
            self._exiting = True
            self.exit(snap.end_reason)

    # ------------------------------------------------------------------ keys

    def action_pilot(self, key: str) -> None:
        if key == "esc" and self._esc_pressed:
            self.action_quit_now("Esc twice")
            return
        self.backend.press(key)
        if key == "esc":
            self._esc_pressed = True
        self.refresh_panels()

    def action_quit_now(self, reason: str = "quit now") -> None:
        """Kill the motors (if they may be running) and end: the backend finishes the cut."""
        self.backend.quit_now(reason)
        self._status.update(f"{reason}: stopping")
        self.refresh_panels()

    def action_toggle_cut(self) -> None:
        snap = self.last_snapshot
        self.backend.set_link_cut(not (snap is not None and snap.link_cut))
        self.refresh_panels()

    def _on_signal(self, sig: int) -> None:
        name = signal.Signals(sig).name
        self.backend.quit_now(f"signal {name}")
        if not self._exiting:
            self._exiting = True
            self.exit(f"signal {name}")


def run(args) -> int:
    """``quadgs fly`` without ``--headless``: see :func:`groundstation.tui.launch.run`."""
    from .launch import run as launch

    return launch(args)
