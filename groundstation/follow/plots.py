"""The follow flight's pictures (matplotlib, Agg): a map of the tracks, the errors over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d

from protocol.errors import ConfigError


def write_plots(folder: Path, metrics, truth, origin) -> list[Path]:
    """``follow_map.png`` (car truth when known, GNSS fixes, fused car, drone; local north up,
    east right) and ``follow_errors.png`` (the fused car's error and the follow distance over
    time); the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the plot folder ({exc.strerror})",
                          source=str(folder)) from None
    a = metrics.arrays()
    written = []
    fig, ax = plt.subplots(figsize=(8, 7))
    true_ne = None
    if truth is not None and origin is not None:
        true_ne = truth.in_frame(origin)
        ax.plot(true_ne[1], true_ne[0], color="black", lw=1.0, label="car (truth)")
    if origin is not None and a["fix_t_s"].size:
        fn, fe, _ = pymap3d.geodetic2ned(a["fix_lat"], a["fix_lon"], origin.alt_m,
                                         origin.lat_deg, origin.lon_deg, origin.alt_m)
        ax.plot(fe, fn, ".", ms=2, color="tab:orange", alpha=0.6, label="GNSS fixes")
    ax.plot(a["car_e"], a["car_n"], color="tab:blue", lw=1.0, label="car (fused)")
    ax.plot(a["drone_e"], a["drone_n"], color="tab:green", lw=1.0, label="drone")
    ax.set_xlabel("east, m")
    ax.set_ylabel("north, m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    ax.set_title("follow: tracks in the drone's local frame")
    written.append(_save(fig, folder / "follow_map.png"))
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t = a["t_s"]
    if true_ne is not None and t.size:
        drive_t = t * metrics.speed
        tn = np.interp(drive_t, truth.t_s, true_ne[0])
        te = np.interp(drive_t, truth.t_s, true_ne[1])
        axes[0].plot(t, np.hypot(a["car_n"] - tn, a["car_e"] - te), lw=0.8)
        axes[0].set_ylabel("fused car error, m")
        dist = np.hypot(tn - a["drone_n"], te - a["drone_e"])
        axes[1].plot(t, dist, lw=0.8, label="drone to car")
        axes[1].axhline(metrics.standoff_m, color="grey", ls="--", label="stand-off")
        axes[1].legend(loc="best")
    else:
        axes[1].plot(t, np.hypot(a["car_n"] - a["drone_n"], a["car_e"] - a["drone_e"]), lw=0.8)
    axes[1].set_ylabel("horizontal distance, m")
    axes[1].set_xlabel("flight time, s")
    written.append(_save(fig, folder / "follow_errors.png"))
    return written


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise ConfigError(f"cannot write the plot ({exc.strerror})", source=str(path)) from None
    finally:
        plt.close(fig)
    return path
