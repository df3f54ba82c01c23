"""Fly the TUI ground station in a real terminal (tmux) for minutes, as a person would, and
report what the link and the loops did.

    python tools/tui_soak.py --minutes 10 [--busy] [--out DIR]

Starts ``quadgs fly --log DIR/soak.tlog --json DIR/soak.json`` in a detached tmux session of
120x36, and repeats a flight pattern with ``tmux send-keys``: take off, hover, track the ellipse,
W/A/S/D steps, land.  ``--busy`` keeps one core busy with an unrelated process meanwhile.  At the
end it quits with Esc, waits for the JSON and prints LINK LOST events, the ground loop's interval
and state-to-command latency, and quadsim's lateness (from its summary line).  Beside the flight
``stall_probe.py`` measures how late the machine itself wakes a sleeping process, so a stall of
the flight can be told apart from one of the machine.  Needs tmux.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

# Run as a script (python tools/tui_soak.py), the repository root is not on the path.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.stall_probe import summary_line  # noqa: E402

SESSION = "quadstack-soak"
#: (key, seconds to wait after it): one pattern lasts about 75 s
PATTERN = ([("t", 5.0), ("h", 1.0), ("r", 52.0), ("h", 2.0)]
           + [("w", 0.3)] * 3 + [("h", 2.0)] + [("a", 0.3)] * 2 + [("d", 0.3)] * 2
           + [("s", 0.3)] * 3 + [("h", 2.0), ("l", 8.0)])


def tmux(*args: str) -> str:
    return subprocess.run(["tmux", *args], check=True, capture_output=True,
                          text=True).stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--busy", action="store_true", help="keep one core busy meanwhile")
    ap.add_argument("--out", type=Path, default=Path("runs/soak"))
    ap.add_argument("--quadgs", default=str(Path(sys.executable).with_name("quadgs")))
    args = ap.parse_args()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    result = out / "soak.json"
    result.unlink(missing_ok=True)
    subprocess.run(["tmux", "kill-session", "-t", SESSION], capture_output=True)
    busy = subprocess.Popen([sys.executable, "-c", "while 1: pass"]) if args.busy else None
    probe_json = out / "machine_probe.json"
    probe_json.unlink(missing_ok=True)
    probe = subprocess.Popen([sys.executable, str(Path(__file__).with_name("stall_probe.py")),
                              "--seconds", str(args.minutes * 60), "--json", str(probe_json)],
                             stdout=subprocess.DEVNULL)
    cmd = f"{args.quadgs} fly --log {out / 'soak.tlog'} --json {result}"
    tmux("new-session", "-d", "-s", SESSION, "-x", "120", "-y", "36", cmd)
    try:
        deadline = time.monotonic() + 90
        while "link up" not in tmux("capture-pane", "-p", "-t", SESSION):
            if time.monotonic() > deadline:
                raise SystemExit("tui_soak: the ground station did not come up in 90 s")
            time.sleep(0.5)
        end = time.monotonic() + args.minutes * 60
        patterns = 0
        while time.monotonic() < end:
            for key, wait_s in PATTERN:
                tmux("send-keys", "-t", SESSION, key)
                time.sleep(wait_s)
            patterns += 1
        tmux("send-keys", "-t", SESSION, "Escape")
        deadline = time.monotonic() + 60
        while not result.exists() and time.monotonic() < deadline:
            time.sleep(0.5)
    finally:
        if busy is not None:
            busy.kill()
        subprocess.run(["tmux", "kill-session", "-t", SESSION], capture_output=True)
    if not result.exists():
        raise SystemExit("tui_soak: no result JSON (the TUI did not exit)")
    time.sleep(1.0)
    report(json.loads(result.read_text()), patterns, out)
    try:
        probe.wait(timeout=120)
    except subprocess.TimeoutExpired:
        probe.kill()
    if probe_json.exists():
        print(summary_line(json.loads(probe_json.read_text())))
    return 0


def report(r: dict, patterns: int, out: Path) -> None:
    link = r["link"]
    print(f"patterns flown {patterns}, duration {r['duration_s']:.0f} s, final {r['final_mode']}")
    print(f"LINK LOST events {link['link_lost_events']}, failsafe events "
          f"{link['failsafe_events']}, states {link['states_received']} "
          f"(missed {link['states_missed']}), sent {link['sent']} acked {link['acked']} "
          f"lost {link['lost']}")
    loop = r.get("loop") or r.get("loop_timing") or {}
    for name in ("interval_ms", "latency_ms", "poll_gap_ms", "compute_ms"):
        s = loop.get(name)
        if s:
            print(f"{name:12s} p50 {s['p50']:.2f} p99 {s['p99']:.2f} max {s['max']:.2f}")
    for name in ("late_cycles", "outages", "late_pct"):
        if name in loop:
            print(f"{name} {loop[name]}")
    sim_log = Path(r["log"]["quadsim"]) if r.get("log", {}).get("quadsim") else None
    if sim_log and sim_log.exists():
        print(sim_log.read_text().strip().splitlines()[-1])
    print(f"logs in {out}")


if __name__ == "__main__":
    sys.exit(main())
