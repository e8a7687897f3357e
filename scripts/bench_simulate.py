#!/usr/bin/env python3
"""`slam simulate` against the clock, as a user runs it: the whole process (start-up, sweeps, bag,
truth files) for 20 s of a 1024-column drive, per preset.

Prints the real-time factor as simulated seconds per wall second (goal: at least 1.0, faster than
real time) and a verdict. The machine's load counts in: run it on a quiet machine, and compare
branches by alternating runs in one sitting (`--repeat`, medians).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ("row_high", "serpentine_high")
GOAL = 1.0  # simulated seconds per wall second


def run_once(preset: str, seconds: float, columns: int, cpus: str | None) -> float:
    """Wall seconds of one `python -m slam simulate` process (pinned to `cpus` with taskset)."""
    with tempfile.TemporaryDirectory(prefix="bench_simulate_") as tmp:
        command = [
            sys.executable,
            "-m",
            "slam",
            "simulate",
            str(Path(tmp) / "out"),
            "--config",
            str(ROOT / "configs" / "simulator" / f"{preset}.yaml"),
            "--seconds",
            f"{seconds:g}",
            "--columns",
            str(columns),
        ]
        if cpus is not None:
            command = ["taskset", "-c", cpus, *command]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        t0 = time.perf_counter()
        subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)
        return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--repeat", type=int, default=1, help="runs per preset (median)")
    parser.add_argument("--cpus", help="taskset CPU list, e.g. 0 for one core")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = []
    for preset in args.presets.split(","):
        walls = [
            run_once(preset, args.seconds, args.columns, args.cpus) for _ in range(args.repeat)
        ]
        wall = statistics.median(walls)
        rows.append(
            {
                "preset": preset,
                "simulated_s": args.seconds,
                "wall_s": wall,
                "runs_s": walls,
                "realtime_factor": args.seconds / wall,
            }
        )
        print(
            f"{preset:16} {args.seconds:6.1f} s simulated / {wall:6.1f} s wall = "
            f"{args.seconds / wall:5.2f}x real time",
            flush=True,
        )
    ok = all(r["realtime_factor"] >= GOAL for r in rows)
    worst = min(r["realtime_factor"] for r in rows)
    print(
        f"goal: simulated s / wall s >= {GOAL:.1f} for every preset: "
        f"{'met' if ok else 'NOT met'} (worst {worst:.2f}x)"
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
