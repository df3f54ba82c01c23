"""The result of a flight session as the ``fly --headless --json`` object (DESIGN.md §7)."""

from __future__ import annotations

from .session import FlightSession
from .teleop.modes import Mode


def session_result(session: FlightSession) -> dict:
    """Final mode, maximum altitude, the link's counters, what the script did, the mode
    timeline and every key press; ``loop`` is the real-time loop's timing (None in lockstep)."""
    now_us = session.now_us if session.now_us is not None else 0
    start_us = session.start_us if session.start_us is not None else now_us
    sample = session.last_sample

    def rel_s(t_us: int) -> float:
        return round((t_us - start_us) / 1e6, 6)

    script = session.script
    return {
        "final_mode": session.pilot.mode.value,
        "max_alt_m": session.max_alt_m,
        "duration_s": rel_s(now_us),
        "end_reason": session.end_reason,
        "error": session.error,
        "landed": session.pilot.mode is Mode.LANDED,
        "link": session.health(now_us).stats(),
        "loop": None if session.timer is None else loop_block(session.timer.summary()),
        "final_state": None if sample is None else {
            "pos_ned_m": [sample.x_m, sample.y_m, sample.z_m], "armed": sample.armed,
            "failsafe": sample.failsafe},
        "script": None if script is None else {
            "text": script.text, "presses": len(script.presses),
            "pressed": session.script_pressed, "done": session.script_done,
            "started_s": None if session.script_start_us is None
            else rel_s(session.script_start_us)},
        "timeline": [{"t_s": rel_s(t), "mode": m.value, "cause": c}
                     for t, m, c in session.timeline],
        "keys": [{"t_s": rel_s(t), "key": r.key, "status": r.status, "message": r.message}
                 for t, r in session.keys],
        "refusals": [{"t_s": rel_s(t), "key": r.key, "reason": r.message}
                     for t, r in session.keys if r.status == "refused"],
    }


def loop_block(summary: dict) -> dict:
    """The ``loop`` block: interval and state-to-command latency (p50/p99/max, ms), late
    cycles and outages first, then the rest of the timer's figures."""
    def three(stats):
        return None if stats is None else {k: stats[k] for k in ("p50", "p99", "max")}

    return {"interval_ms": three(summary["interval_ms"]),
            "latency_ms": three(summary["latency_ms"]),
            "late_cycles": summary["late_cycles"], "outages": summary["outages"],
            "compute_ms": three(summary["compute_ms"]),
            "poll_gap_ms": three(summary["poll_gap_ms"]),
            "answers": summary["answers"], "polls": summary["polls"],
            "nominal_period_ms": summary["nominal_period_ms"],
            "gc_max_ms": summary["gc_max_ms"], "gc_collections": summary["gc_collections"]}
