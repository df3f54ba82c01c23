"""How late this machine wakes a sleeping process: a reference for real-time figures.

    python tools/stall_probe.py --seconds 600 [--json FILE]

Sleeps 1 ms at a time for ``--seconds`` and records how much later than asked each wake-up
came, as a histogram and a list of the wake-ups later than 10 ms (with their time since the
start).  It does nothing else, so a late wake-up here is the machine's (another process holding
both cores, a virtual CPU not scheduled by its host), not the flight's.  On Linux it also reports
the CPU time the host stole from this virtual machine meanwhile (``steal`` of ``/proc/stat``).
``tools/tui_soak.py`` runs it beside a flight, so a stall of the flight can be told apart from
one of the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

#: Upper edges of the lateness histogram's bins, ms (the last bin is open).
EDGES_MS = (1, 2, 5, 10, 20, 50, 100)
#: Wake-ups later than this are listed one by one.
LISTED_LATE_MS = 10.0


def steal_ms() -> float | None:
    """CPU time the host stole from this machine since boot, ms; ``None`` where unknown."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) * 1000.0 / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def probe(seconds: float, period_s: float = 0.001) -> dict:
    """Sleep ``period_s`` at a time for ``seconds``; the lateness figures (see the module)."""
    hist = [0] * (len(EDGES_MS) + 1)
    listed: list[tuple[float, float]] = []
    worst_ms = 0.0
    steal_start = steal_ms()
    start = last = time.monotonic()
    while last - start < seconds:
        time.sleep(period_s)
        now = time.monotonic()
        late_ms = (now - last - period_s) * 1000.0
        last = now
        hist[sum(late_ms > edge for edge in EDGES_MS)] += 1
        worst_ms = max(worst_ms, late_ms)
        if late_ms > LISTED_LATE_MS:
            listed.append((round(now - start, 2), round(late_ms, 1)))
    steal_end = steal_ms()
    return {
        "seconds": round(last - start, 1),
        "max_late_ms": round(worst_ms, 2),
        "hist_edges_ms": list(EDGES_MS),
        "hist": hist,
        "late_over_10ms": listed,
        "steal_ms": (None if steal_start is None or steal_end is None
                     else round(steal_end - steal_start, 1)),
    }


def summary_line(r: dict) -> str:
    """One line for a person: the worst wake-up, the bins above 5 ms, the stolen time."""
    edges = r["hist_edges_ms"]
    labels = [f"{lo}-{hi}" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    labels.append(f">{edges[-1]}")
    bins = " ".join(f"{label}:{n}" for label, n in zip(labels[2:], r["hist"][3:], strict=True))
    steal = "unknown" if r["steal_ms"] is None else f"{r['steal_ms']:.0f} ms"
    return (f"machine: a 1 ms sleep woke up to {r['max_late_ms']:.1f} ms late over "
            f"{r['seconds']:.0f} s (ms {bins}); host steal {steal}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args()
    r = probe(args.seconds)
    if args.json:
        args.json.write_text(json.dumps(r))
    print(summary_line(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
