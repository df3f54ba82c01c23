"""The ground station's screen: fly with the keyboard, watch the drone and the link.

``quadgs`` (= ``quadgs fly``) runs :func:`groundstation.tui.launch.fly_in_tui`: the flight runs in
the flight core process (:mod:`~groundstation.tui.core`, behind
:class:`~groundstation.tui.backend.CoreBackend`), where rendering cannot starve it; the textual app
(:mod:`~groundstation.tui.app`) draws immutable snapshots (:mod:`~groundstation.tui.snapshot`,
:mod:`~groundstation.tui.status`) in panels (:mod:`~groundstation.tui.panels`,
:mod:`~groundstation.tui.track_plot`) and forwards keys.  The screen reads the ground station's
state and events, never the codecs or the link's internals.
"""
