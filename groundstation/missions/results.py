"""A batch's JSON (DESIGN.md §7): what was flown, how many finished, per-trial figures and a
``{mean, p50, p95, max}`` block per metric.

A metric whose trials give a list (``gate_split_s``, ``checkpoint_time_s``) gets a list of
blocks, one per element.  Trials that have no value for a metric (a lap that never finished)
are left out of its block; ``n`` says how many counted.  Everything that depends on the wall
clock is in ``timing`` (and each trial's ``wall_s``); the rest is identical for a seed whatever
ran the trials.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

#: Keys that vary with the machine, not the seed.
TIMING_KEYS = ("timing", "wall_s")


def summary(values) -> dict | None:
    """``{mean, p50, p95, max, n}`` of the finite values (None when there are none)."""
    vals = np.array([float(v) for v in values if v is not None and math.isfinite(float(v))])
    if not len(vals):
        return None
    return {"mean": float(vals.mean()), "p50": float(np.percentile(vals, 50)),
            "p95": float(np.percentile(vals, 95)), "max": float(vals.max()), "n": int(len(vals))}


def summary_of(per_trial: list[dict], key: str):
    """The block of ``key``: one block, or one per element when the trials give lists."""
    values = [t.get(key) for t in per_trial]
    if any(isinstance(v, list) for v in values):
        width = max(len(v) for v in values if isinstance(v, list))
        return [summary(v[i] for v in values if isinstance(v, list) and len(v) > i)
                for i in range(width)]
    return summary(values)


def batch_result(mission_cls, course, options, *, seed: int, per_trial: list[dict],
                 wall_s: float, workers: int, executor: str) -> dict:
    """The JSON object of one ``quadgs mission`` run."""
    crashed = [t.get("crash") for t in per_trial]
    out = {
        "mission": mission_cls.name,
        "course": course.name,
        "course_file": course.source,
        "path_length_m": course.path_length_m() if course.kind != "capture" else None,
        "preset": options.preset,
        "controller": (options.controller if options.controller_module is None
                       else f"module:{options.controller_module}"),
        "sensors": options.sensors,
        "link": options.link,
        "payload_kg": options.payload_kg,
        "seed": seed,
        "trials": len(per_trial),
        "finished": sum(1 for t in per_trial if t.get("finished")),
        "outcomes": dict(sorted(Counter(t["outcome"] for t in per_trial).items())),
        "crashes": summary(1.0 if c else 0.0 for c in crashed),
        "crash_reasons": dict(sorted(Counter(c for c in crashed if c).items())),
    }
    for key in mission_cls.metrics:
        out[key] = summary_of(per_trial, key)
    out["per_trial"] = [{k: v for k, v in t.items() if k != "series"} for t in per_trial]
    out["timing"] = {"wall_s": wall_s, "trials_per_s": len(per_trial) / wall_s if wall_s else
                     None, "workers": workers, "executor": executor}
    return out


def without_timing(result):
    """``result`` without the fields that depend on the wall clock (for comparisons)."""
    if isinstance(result, dict):
        return {k: without_timing(v) for k, v in result.items() if k not in TIMING_KEYS}
    if isinstance(result, list):
        return [without_timing(v) for v in result]
    return result
