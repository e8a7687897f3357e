#!/usr/bin/env python3
"""`slam compare` scaling and cache reuse, measured in one run on this machine.

1. The same 8-cell sweep (2 simulated rows x 4 pre-filters, one GNSS scenario) on a local
   cluster of 1 worker and of 2 workers, each from an empty study folder: goal >= 1.7x faster.
2. A second GNSS scenario over the same 8 (bag, filter) pairs, in the 2-worker folder whose cache
   holds their front ends: goal >= 3x cheaper than the first sweep.

Times are the whole command's wall time (cluster start, tables and plots included). The drives
are 60 s long, so a cell takes about a minute, still less than the minutes a real bag takes.

    .venv/bin/python scripts/bench_compare.py --out /tmp/bench_compare      # about 20 minutes
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SLAM = [sys.executable, "-m", "slam"]
FILTERS = "[none, min_height, crop_ground, ransac_ground]"


def sh(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def simulated(out: Path, preset: str, seconds: float) -> Path:
    if not (out / "meta.json").exists() or _seconds(out) != seconds:
        shutil.rmtree(out, ignore_errors=True)
        config = ROOT / "configs" / "simulator" / f"{preset}.yaml"
        sh([*SLAM, "simulate", str(out), "--config", str(config), "--seconds", str(seconds)])
    return out / "run.bag"


def _seconds(sim: Path) -> float | None:
    """The drive length a simulation folder was made with."""
    return json.loads((sim / "meta.json").read_text())["config"]["drive"]["seconds"]


def spec(path: Path, bags: list[Path], gnss: str) -> Path:
    entries = "".join(f"  - {{name: {b.parent.name}, path: {b}}}\n" for b in bags)
    path.write_text(f"name: bench\nbags:\n{entries}filters: {FILTERS}\ngnss: [{gnss}]\n")
    return path


def compare(spec_file: Path, out: Path, workers: int) -> float:
    return sh([*SLAM, "compare", str(spec_file), "--out", str(out), "--workers", str(workers)])


def cells_ok(out: Path) -> int:
    with open(out / "results.csv") as f:
        return sum(r["status"] == "ok" for r in csv.DictReader(f))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_compare"))
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated drive length")
    args = parser.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    bags = [simulated(out / name, name, args.seconds) for name in ("row_low", "row_high")]
    first = spec(out / "first.yaml", bags, "all")
    second = spec(out / "second.yaml", bags, "none")
    for folder in ("one_worker", "two_workers"):
        shutil.rmtree(out / folder, ignore_errors=True)

    one = compare(first, out / "one_worker", 1)
    two = compare(first, out / "two_workers", 2)
    again = compare(second, out / "two_workers", 2)
    assert cells_ok(out / "one_worker") == cells_ok(out / "two_workers") == 8
    assert cells_ok(out / "two_workers") == 8  # the second spec's cells replace the tables
    speedup, reuse = one / two, two / again
    print(f"8 cells ({len(bags)} bags x 4 filters, {args.seconds:g} s drives, 1024 columns)")
    print(f"  1 worker : {one:6.1f} s")
    print(
        f"  2 workers: {two:6.1f} s  -> {speedup:.2f}x (goal >= 1.7: {'met' if speedup >= 1.7 else 'NOT met'})"
    )
    print(
        f"second GNSS scenario over the same cells, front ends from the cache: {again:6.1f} s "
        f"-> {reuse:.1f}x cheaper (goal >= 3: {'met' if reuse >= 3 else 'NOT met'})"
    )


if __name__ == "__main__":
    main()
