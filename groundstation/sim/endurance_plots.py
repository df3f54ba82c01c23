"""``sim endurance --plot DIR``: the KTH thesis's Figures 14 and 15 for each setup flown.

Figure 14: the motor voltage and current (the highest of the four motors) and the total power
drawn from the pack against time; Figure 15: the energy drawn against time beside the threshold
at which the pack counts as spent (its usable charge at the nominal voltage).
"""

from __future__ import annotations

from pathlib import Path

from ..missions.plots import plot_directory


def write_endurance_plots(directory: str, result: dict, series: dict) -> list[str]:
    """Write ``endurance_<setup>_power.png`` and ``endurance_<setup>_energy.png``; their paths."""
    plt, out = plot_directory(directory)
    written = []
    for name, s in series.items():
        figures = result["setups"][name]
        t_min = [t / 60.0 for t in s.t_s]
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for ax, values, label in ((axes[0], s.motor_v, "motor voltage, V"),
                                  (axes[1], s.motor_a, "motor current, A"),
                                  (axes[2], s.power_w, "total power, W")):
            ax.plot(t_min, values, lw=0.8)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].set_title(f"setup {name}: {figures['description']}", fontsize=9)
        axes[2].set_xlabel("time, min")
        written.append(_save(plt, fig, out / f"endurance_{name}_power.png"))

        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(s.t_s, s.energy_j, color="green", label="energy drawn")
        ax.axhline(figures["battery"]["usable_energy_j"], color="red", ls=":",
                   label="threshold (usable charge at nominal voltage)")
        if figures["energy_threshold_time_s"] is not None:
            ax.axvline(figures["energy_threshold_time_s"], color="red", lw=0.6, alpha=0.5)
        ax.set_xlabel("time, s")
        ax.set_ylabel("energy, J")
        ax.set_title(f"setup {name}: {figures['flight_time_s'] / 60.0:.1f} min", fontsize=9)
        ax.legend(loc="lower right")
        ax.grid(True, alpha=0.3)
        written.append(_save(plt, fig, out / f"endurance_{name}_energy.png"))
    return written


def _save(plt, fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
