"""The mapper over drives of growing length: whether its memory, its time per scan and its back
end stay flat as the drive grows, and its accuracy at the longest.

Each duration is a serpentine through a park of 60 m rows in high vegetation, as many corridors
as the duration needs, scanned by a sparse LiDAR (32 beams, 512 columns) so that an hour of bag
fits the disk. Each is mapped with the default config by `slam run` (a subprocess, whose process
tree's memory is sampled), without GNSS and with GNSS only at the row ends, and scored against
the simulator's truth as `slam evaluate` does. The same bag is then pre-filtered by `slam filter`
(the min_height preset) and studied by `slam compare` (no filter; every fix and none, on one
worker): their peak memory and time per scan should not grow with the drive either.

    .venv/bin/python scripts/bench_scale.py --out /tmp/bench_scale            # 5, 10, 20, 40 min
    .venv/bin/python scripts/bench_scale.py --out /tmp/bench_scale --minutes 1 4   # a look
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import psutil
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scripts.bench_run import accuracy  # noqa: E402
from slam.sim.config import SimConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SLAM = [sys.executable, "-m", "slam"]
ROW_LENGTH = 60.0  # m, the serpentine_high preset's rows
BEAMS, COLUMNS = 32, 512
SAMPLE_EVERY = 0.25  # s between two samples of the memory
WARM_UP_SCANS = 600  # enough for three submaps and a loop search
CASES = {  # name: (slam run flags, given the simulation's folder; trajectory alignment)
    "no GNSS": (lambda sim: ["--no-gnss"], "start"),
    "GNSS at row ends": (lambda sim: ["--gnss-dropout", f"region:{sim / 'rows.geojson'}"], "none"),
}
GOALS = {
    "memory": 1.3,  # peak RSS of the longest drive over the shortest's
    "pace": 1.2,  # CPU time per scan in the last tenth of the longest drive over the first's
    "back end": 0.10,  # loop search and final solve, fraction of the longest drive's wall time
    "no GNSS": 0.30,  # m, mean error at the longest drive
    "GNSS at row ends": 0.03,  # m
}


TOOLS = ("slam filter", "slam compare")


@dataclass
class ToolMeasured:
    minutes: float
    tool: str
    scans: int
    wall: float  # s, the whole command
    peak_mb: float  # peak RSS of its process tree (the compare's Dask workers included)


@dataclass
class Measured:
    minutes: float
    case: str
    scans: int
    wall: float  # s, the whole `slam run`
    first: float  # s per scan in the first tenth of the drive
    last: float  # and in the last tenth
    cpu_first: float  # CPU s per scan (every thread's) in the first tenth: what the
    cpu_last: float  # machine's other work does not change; and in the last tenth
    peak_mb: float  # peak RSS of the process tree
    loop_search: float  # s
    final_solve: float  # s: the solve with the closures, or the only solve without any
    points: int  # map.ply's
    mean: float  # m, mean position error against the truth


def park(minutes: float) -> dict:
    """The simulator config of a serpentine lasting `minutes`: corridors enough to drive it
    (each a row's length at cruising speed and a U-turn at turn speed), one row more."""
    defaults = SimConfig()
    drive, spacing = defaults.drive, defaults.park.row_spacing
    past_ends = 8.0  # m: the path runs 4 m past the rows at each end
    corridor = (ROW_LENGTH + past_ends) / drive.speed + math.pi * spacing / 2 / drive.turn_speed
    corridors = max(2, math.ceil((60 * minutes - drive.standstill) / corridor) + 1)
    return {
        "simulator": {
            "seed": 0,
            "vegetation": {"level": "high"},
            "park": {"row_length": ROW_LENGTH, "rows": corridors + 1},
            "lidar": {"beams": BEAMS, "columns": COLUMNS},
            "drive": {
                "scenario": "serpentine",
                "corridors": corridors,
                "corridor": 0,
                "seconds": 60 * minutes,
            },
        }
    }


def simulate(folder: Path, minutes: float) -> Path:
    """The drive's bag, simulated into `folder` unless it is there."""
    if not (folder / "meta.json").exists():
        folder.parent.mkdir(parents=True, exist_ok=True)
        config = folder.parent / f"{folder.name}.yaml"
        config.write_text(yaml.safe_dump(park(minutes)))
        command = [*SLAM, "simulate", str(folder), "--config", str(config), "--force"]
        subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return folder / "run.bag"


def tree_rss(process: psutil.Process) -> int:
    """Bytes resident in the process and its children now (0 once it is gone)."""
    total = 0
    try:
        for p in [process, *process.children(recursive=True)]:
            total += p.memory_info().rss
    except psutil.Error:
        pass
    return total


def run_sampled(command: list[str]) -> tuple[float, float]:
    """Run `command`; its wall time (s) and the peak RSS of its process tree (MB)."""
    start = time.perf_counter()
    child = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL)
    process, peak, done = psutil.Process(child.pid), [0], threading.Event()

    def sample() -> None:
        while not done.wait(SAMPLE_EVERY):
            peak[0] = max(peak[0], tree_rss(process))

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    code = child.wait()
    done.set()
    sampler.join()
    if code != 0:
        raise SystemExit(f"{' '.join(command)} failed ({code})")
    return time.perf_counter() - start, peak[0] / 2**20


def warm_up(sim: Path, out: Path) -> None:
    """A short run first, unmeasured: the first run after a change compiles the numba kernels
    (and caches them), which would add about 80 MB and some seconds to the shortest drive's."""
    config = out / "warm_up.yaml"
    config.write_text(yaml.safe_dump({"input": {"max_scans": WARM_UP_SCANS}}))
    run = out / "warm_up"
    command = [*SLAM, "run", str(sim / "run.bag"), "--out", str(run), "--force", "--no-gnss"]
    subprocess.run(
        [*command, "--config", str(config)], check=True, cwd=ROOT, stdout=subprocess.DEVNULL
    )
    shutil.rmtree(run)


def measure(sim: Path, run: Path, minutes: float, case: str) -> Measured:
    flags, align = CASES[case]
    command = [*SLAM, "run", str(sim / "run.bag"), "--out", str(run), "--force", *flags(sim)]
    wall, peak = run_sampled(command)
    report = json.loads((run / "run.json").read_text())
    peak = max(peak, *report["peak_memory_mb"].values())  # the samples can miss a short peak
    seconds, pace = report["seconds"], report["seconds_per_scan_by_tenth"]
    wall_pace, cpu_pace = pace["wall"], pace["cpu"]
    closure_solve = seconds.get("closure_solve")
    return Measured(
        minutes,
        case,
        report["counts"]["nodes"],
        wall,
        wall_pace[0],
        wall_pace[-1],
        cpu_pace[0],
        cpu_pace[-1],
        peak,
        seconds.get("loops", 0.0) - (closure_solve or 0.0),
        seconds["solve"] if closure_solve is None else closure_solve,
        json.loads((run / "map.json").read_text())["points"],
        accuracy(run, sim / "reference_tum.txt", align)["global_error"]["mean"],
    )


def measure_tools(sim: Path, out: Path, minutes: float, scans: int) -> list[ToolMeasured]:
    """`slam filter` and `slam compare` over the drive's bag, each timed and sampled."""
    filtered = out / f"filtered_{minutes:g}min.bag"
    command = [*SLAM, "filter", str(sim / "run.bag"), str(filtered), "--config", "min_height"]
    rows = [ToolMeasured(minutes, TOOLS[0], scans, *run_sampled([*command, "--force"]))]
    filtered.unlink()
    spec = out / f"study_{minutes:g}min.yaml"
    bag = {"name": "drive", "path": str(sim / "run.bag")}
    spec.write_text(
        yaml.safe_dump(
            {
                "name": f"{minutes:g} minutes",
                "bags": [bag],
                "filters": ["none"],
                "gnss": ["all", "none"],
            }
        )
    )
    study = out / f"study_{minutes:g}min"
    command = [*SLAM, "compare", str(spec), "--out", str(study), "--workers", "1"]
    if study.exists():
        shutil.rmtree(study)  # measured afresh, not resumed
    rows.append(ToolMeasured(minutes, TOOLS[1], scans, *run_sampled(command)))
    return rows


def print_tools(rows: list[ToolMeasured]) -> None:
    print(
        f"{'min':>5s} {'command':14s} {'scans':>6s} {'wall s':>7s} {'ms/scan':>8s} {'peak MB':>8s}"
    )
    for r in rows:
        per_scan = 1000 * r.wall / r.scans
        print(
            f"{r.minutes:5g} {r.tool:14s} {r.scans:6d} {r.wall:7.0f} {per_scan:8.1f} {r.peak_mb:8.0f}"
        )
    for tool in TOOLS:
        mine = sorted((r for r in rows if r.tool == tool), key=lambda r: r.minutes)
        if len(mine) < 2:
            continue
        short, long = against_shortest(tool, mine)
        pace = (long.wall / long.scans) / (short.wall / short.scans)
        print(verdict("wall s/scan, longest over shortest", pace, GOALS["pace"]))


def print_table(rows: list[Measured]) -> None:
    print(
        f"{'min':>5s} {'case':17s} {'scans':>6s} {'wall s':>7s} {'s/scan 1st':>10s} "
        f"{'s/scan last':>11s} {'cpu 1st':>7s} {'cpu last':>8s} {'peak MB':>8s} {'loops s':>8s} {'solve s':>8s} "
        f"{'map points':>11s} {'mean m':>7s}"
    )
    for r in rows:
        print(
            f"{r.minutes:5g} {r.case:17s} {r.scans:6d} {r.wall:7.0f} {r.first:10.3f} "
            f"{r.last:11.3f} {r.cpu_first:7.3f} {r.cpu_last:8.3f} {r.peak_mb:8.0f} {r.loop_search:8.2f} {r.final_solve:8.2f} "
            f"{r.points:11d} {r.mean:7.3f}"
        )


def verdict(name: str, value: float, goal: float) -> str:
    return f"  {name:44s} {value:7.3f}  {'ok' if value <= goal else 'NO'} (goal <= {goal:g})"


def against_shortest(label: str, mine: list) -> tuple:
    """The shortest and the longest drive of `mine` (sorted by duration), after their heading
    and the memory goal, which every command shares."""
    short, long = mine[0], mine[-1]
    print(f"{label}, {long.minutes:g} min against {short.minutes:g} min:")
    ratio = long.peak_mb / short.peak_mb
    print(verdict("peak RSS, longest over shortest", ratio, GOALS["memory"]))
    return short, long


def print_goals(rows: list[Measured]) -> None:
    for case in CASES:
        mine = sorted((r for r in rows if r.case == case), key=lambda r: r.minutes)
        if not mine:
            continue
        short, long = against_shortest(case, mine)
        pace = long.cpu_last / long.cpu_first
        print(verdict("CPU s/scan, last tenth over first", pace, GOALS["pace"]))
        print(f"  {'(wall s/scan, last tenth over first)':44s} {long.last / long.first:7.3f}")
        share = (long.loop_search + long.final_solve) / long.wall
        print(verdict("loop search + final solve, share of wall", share, GOALS["back end"]))
        print(verdict("mean error (m)", long.mean, GOALS[case]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_scale"))
    parser.add_argument(
        "--minutes", type=float, nargs="+", default=[5, 10, 20, 40], help="drive durations"
    )
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument(
        "--keep-bags",
        action="store_true",
        help="keep each simulation after its runs (a minute of bag is about 0.5 GB)",
    )
    parser.add_argument(
        "--no-tools",
        dest="tools",
        action="store_false",
        help="skip `slam filter` and `slam compare` over each bag",
    )
    args = parser.parse_args()
    rows, tools = [], []
    for minutes in sorted(args.minutes):
        sim = args.out / f"sim_{minutes:g}min"
        simulate(sim, minutes)
        if not rows:
            warm_up(sim, args.out)
        for case in args.cases:
            run = args.out / f"run_{minutes:g}min_{case.replace(' ', '_')}"
            rows.append(measure(sim, run, minutes, case))
            print_table(rows[-1:])
        if args.tools:
            tools += measure_tools(sim, args.out, minutes, rows[-1].scans)
            print_tools(tools[-2:])
        if not args.keep_bags:
            (sim / "run.bag").unlink()
            (sim / "meta.json").unlink()  # simulated again when asked again
    print()
    print_table(rows)
    print()
    print_goals(rows)
    if tools:
        print()
        print_tools(tools)


if __name__ == "__main__":
    main()
