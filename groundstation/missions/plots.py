"""``--plot DIR``: a batch's figures as PNG (matplotlib, Agg backend).

Every mission: the first trials' true paths with the course (top-down and side), the RMSE
histograms, the inputs of trial 0 over time.  Race: the lap-time histogram and the per-gate
split bars.  Checkpoints: the split bars and a table like the Leuven report's (the time from
each checkpoint to the next beside the report's averages).  Capture: capture and return times.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol.errors import ConfigError

#: The Leuven report's averages per checkpoint (its Tables 1-3), s: (controller, payload) ->.
LEUVEN_AVERAGES_S = {("lqr", False): 3.743, ("lqr-i", False): 3.850, ("lqg", False): 3.921,
                     ("lqr", True): 3.329, ("lqr-i", True): 4.057, ("lqg", True): 4.207}


def plot_directory(directory: str):
    """``(pyplot on the Agg backend, the Path of directory, created)`` for a ``--plot DIR``.

    Raises
    ------
    ConfigError
        The directory cannot be made.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot make the plot directory ({exc.strerror})",
                          source=directory, key="--plot") from exc
    return plt, out


def write_plots(directory: str, batch, result: dict, per_trial: list[dict]) -> list[str]:
    """Write the batch's figures into ``directory`` (created); their paths."""
    plt, out = plot_directory(directory)
    written = []

    def save(fig, name: str) -> None:
        path = out / f"{result['mission']}_{name}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(str(path))

    series = [t["series"] for t in per_trial if "series" in t]
    if series:
        save(_paths(plt, batch.course, series), "trajectory")
        save(_inputs(plt, series[0]), "inputs")
    save(_histograms(plt, per_trial, ("rmse_est_m", "rmse_des_m"), "RMSE, m"), "rmse")
    mission = result["mission"]
    if mission == "race":
        save(_histograms(plt, per_trial, ("lap_time_s",), "lap time, s"), "lap_time")
        save(_splits(plt, result["gate_split_s"], "gate"), "gate_splits")
    elif mission == "checkpoints":
        save(_splits(plt, result["checkpoint_time_s"], "checkpoint"), "checkpoint_splits")
        save(_leuven_table(plt, result), "table")
    elif mission == "capture":
        save(_histograms(plt, per_trial, ("capture_time_s", "return_time_s"), "time, s"),
             "times")
    return written


def _paths(plt, course, series: list[dict]):
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 5))
    for i, s in enumerate(series):
        pos = s["true_ned_m"]
        # z-up for the eye: east is y-left's opposite, up is -down
        top.plot(pos[:, 0], -pos[:, 1], lw=1, label=f"trial {i}")
        side.plot(s["t_s"], -pos[:, 2], lw=1)
    for g in course.gates:
        c, d, r = g.center_ned_m, g.direction_ned, g.pass_radius_m
        across = np.array([-d[1], d[0], 0.0]) * r
        ends = np.array([c - across, c + across])
        top.plot(ends[:, 0], -ends[:, 1], "k-", lw=3)
    for k, cp in enumerate(course.checkpoints):
        top.plot(cp.position_ned_m[0], -cp.position_ned_m[1], "ko")
        top.annotate(str(k + 1), (cp.position_ned_m[0], -cp.position_ned_m[1]))
    if course.nest_ned_m is not None:
        top.plot(course.nest_ned_m[0], -course.nest_ned_m[1], "k^", ms=10, label="nest")
    top.set(xlabel="x (forward), m", ylabel="y (left), m", title=f"{course.name}: top down")
    top.axis("equal")
    top.legend(fontsize=7)
    side.set(xlabel="t, s", ylabel="height, m", title="side: height over time")
    return fig


def _inputs(plt, s: dict):
    fig, (thrust, torque) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    w = s["wrench"]
    thrust.plot(s["t_s"], w[:, 0])
    thrust.set(ylabel="thrust, N", title="inputs of trial 0 (applied wrench)")
    for i, name in enumerate(("tau_x", "tau_y", "tau_z")):
        torque.plot(s["t_s"], w[:, i + 1], label=name)
    torque.set(xlabel="t, s", ylabel="torque (FRD), N m")
    torque.legend()
    return fig


def _histograms(plt, per_trial: list[dict], keys: tuple[str, ...], xlabel: str):
    fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 4), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        values = [t[key] for t in per_trial if t.get(key) is not None]
        if values:
            ax.hist(values, bins=min(20, max(5, len(values) // 3)))
        ax.set(xlabel=xlabel, ylabel="trials", title=f"{key} ({len(values)} trials)")
    return fig


def _splits(plt, blocks, what: str):
    fig, ax = plt.subplots(figsize=(8, 4))
    blocks = [b for b in (blocks or []) if b]
    if blocks:
        means = [b["mean"] for b in blocks]
        spread = [b["p95"] - b["mean"] for b in blocks]
        ax.bar(range(1, len(blocks) + 1), means, yerr=[np.zeros(len(blocks)), spread])
    ax.set(xlabel=what, ylabel="time from the previous one, s (bar: mean, whisker: p95)",
           title=f"per-{what} splits")
    return fig


def _leuven_table(plt, result: dict):
    splits = result.get("checkpoint_time_s") or []
    payload = result.get("payload_kg", 0.0) > 0.0
    report = LEUVEN_AVERAGES_S.get((result["controller"], payload))
    rows = [[f"From checkpoint {i} to {i + 1}", f"{b['mean']:.2f} s" if b else "-"]
            for i, b in enumerate(splits)]
    mean = result.get("mean_checkpoint_time_s")
    rows.append(["Average time", f"{mean['mean']:.3f} s" if mean else "-"])
    rows.append(["Leuven report's average", f"{report:.3f} s" if report else "-"])
    rows.append(["Number of checkpoints reached (mean)",
                 f"{result['reached']['mean']:.1f}" if result.get("reached") else "-"])
    fig, ax = plt.subplots(figsize=(7, 0.4 * len(rows) + 1))
    ax.axis("off")
    ax.table(cellText=rows, colLabels=[f"{result['controller']} - simulation report "
                                       f"(payload {result['payload_kg']:g} kg)", ""],
             loc="center", cellLoc="left")
    return fig
