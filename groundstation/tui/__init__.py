"""The ground station's screen: fly with the keyboard, watch the drone and the link.

``quadgs`` (= ``quadgs fly``) runs :func:`groundstation.tui.launch.run`: the embedded simulated
drone as a ``quadsim --pty`` child (:mod:`~groundstation.tui.child`), or ``--serial PORT``; the
flight session in its own thread on the wall clock (:mod:`~groundstation.tui.backend`); the
textual app (:mod:`~groundstation.tui.app`) drawing immutable snapshots
(:mod:`~groundstation.tui.snapshot`) in panels (:mod:`~groundstation.tui.panels`,
:mod:`~groundstation.tui.track_plot`).  The app reads the ground station's state, never the
codecs, and never sets the pace of the control loop.
"""
