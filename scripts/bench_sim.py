#!/usr/bin/env python3
"""Simulator speed: wall time per simulated second at 1024 columns (goal: faster than real time).

Runs `slam.sim.simulate` on the default row drive for each vegetation level, with one worker process
and with one per core, and prints the real-time factor (wall / simulated; < 1 is faster than real time)
together with the time of the sweeps alone in the same run, as the baseline the rest adds to.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from slam.sim.config import SimConfig  # noqa: E402
from slam.sim.lidar import Lidar  # noqa: E402
from slam.sim.scene import Scene  # noqa: E402
from slam.sim.simulation import simulate  # noqa: E402
from slam.sim.sweeps import sweep_rng  # noqa: E402
from slam.sim.trajectory import Trajectory  # noqa: E402


def sweeps_only(config: SimConfig, start: float, count: int) -> float:
    """Seconds per sweep of the LiDAR model alone (no IMU, GNSS or bag writing)."""
    scene = Scene(config)
    trajectory = Trajectory(config, scene)
    lidar = Lidar(config.lidar)
    t0 = time.perf_counter()
    for k in range(count):
        lidar.sweep(scene, trajectory, start + k * lidar.period, sweep_rng(0, k))
    return (time.perf_counter() - t0) / count


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--levels", default="none,low,high")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    rows = []
    for level in args.levels.split(","):
        config = SimConfig.model_validate(
            {
                "lidar": {"columns": args.columns},
                "vegetation": {"level": level},
                "drive": {"seconds": args.seconds},
            }
        )
        per_sweep = sweeps_only(config, start=10.0, count=10)
        for workers in sorted({1, min(2, cores)}):
            with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
                t0 = time.perf_counter()
                result = simulate(config, Path(tmp), workers=workers)
                wall = time.perf_counter() - t0
            rows.append(
                {
                    "vegetation": level,
                    "workers": workers,
                    "simulated_s": result.duration,
                    "wall_s": wall,
                    "realtime_factor": wall / result.duration,
                    "sweep_ms": per_sweep * 1e3,
                    "sweep_realtime_factor": per_sweep / config.lidar.rate_hz**-1,
                }
            )
    print(
        f"{'vegetation':10} {'workers':>7} {'simulated':>9} {'wall':>7} {'RTF':>6} {'sweep alone':>12}"
    )
    for r in rows:
        print(
            f"{r['vegetation']:10} {r['workers']:7d} {r['simulated_s']:8.1f}s {r['wall_s']:6.1f}s "
            f"{r['realtime_factor']:6.2f} {r['sweep_ms']:9.1f} ms"
        )
    best = {
        lvl: min(r["realtime_factor"] for r in rows if r["vegetation"] == lvl)
        for lvl in {r["vegetation"] for r in rows}
    }
    ok = all(v < 1.0 for v in best.values())
    print(
        f"goal: faster than real time (RTF < 1) with {min(2, cores)} workers: {'met' if ok else 'NOT met'} "
        f"(best RTF {', '.join(f'{k} {v:.2f}' for k, v in sorted(best.items()))})"
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
