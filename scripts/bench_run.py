"""The mapper's targets, measured on the simulator (1024 columns) and on the real KITTI drive
from ../shared.

Accuracy: a 130 m row in high vegetation, without GNSS, with GNSS only at the row ends, and with
RTK throughout. A row in low vegetation, without GNSS. The serpentine in high vegetation
(two corridors and a return, a loop) without GNSS, with GNSS only at the row ends, and with the IMU
factors; its loop closures must be found, and none may be false. Filters: every filter preset
against `none` on three of these cases, and the exact removal of simulated classes by their
labels. Throughput: `slam run` against plain KISS-ICP on the same bag in the same run. KITTI: the
real-time factor, and the path length against plain KISS-ICP's.

    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run            # about 100 minutes
    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run --seconds 40 --no-presets  # a look
    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run --cases "row low, no GNSS"
    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run --cases --no-presets  # throughput
    .venv/bin/python scripts/bench_run.py --out /tmp/seed3 --seed 3 --no-presets  # unseen drives
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP

from evaluation.evaluate import EvaluationOptions, evaluate
from slam.io.open_source import open_source
from slam.io.trajectory_files import read_trajectory

ROOT = Path(__file__).resolve().parents[1]
SLAM = [sys.executable, "-m", "slam"]
KITTI = ROOT.parent / "shared" / "data" / "kitti_raw_2011_09_26_drive_0005"
TARGETS = {  # case: (mean, final, per-second total), metres; None = no target
    "row high, no GNSS": (0.30, 0.50, 0.03),
    "row high, GNSS at row ends": (0.10, None, None),
    "row high, RTK throughout": (0.03, None, None),
    "row low, no GNSS": (0.30, 0.50, 0.03),
    "serpentine high, no GNSS": (0.50, None, None),
    "serpentine high, GNSS at row ends": (0.05, None, None),
    "serpentine high, no GNSS, IMU": (0.50, None, None),
}
SIMULATIONS = {  # simulation: (its folder in --out, simulator preset, GNSS model)
    "row high": ("sim_park", "row_high", "park"),
    "row open": ("sim_open", "row_high", "open"),
    "row low": ("sim_row_low", "row_low", "park"),
    "serpentine high": ("sim_serpentine_high", "serpentine_high", "park"),
}
PRESET_CASES = ("row low, no GNSS", "serpentine high, no GNSS", "serpentine high, GNSS at row ends")
PRESET_COST = 0.10  # a filter may cost this fraction of `none`'s mean error
FALSE_CLOSURE = 0.5  # m: a closure this far from the true relative pose is false


def sh(args: list[str]) -> None:
    subprocess.run(args, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def simulate(out: Path, preset: str, seconds: float | None, gnss: str, seed: int | None) -> Path:
    if not (out / "meta.json").exists():
        extra = ["--seconds", str(seconds)] if seconds else []
        extra += ["--seed", str(seed)] if seed is not None else []
        config = ROOT / "configs" / "simulator" / f"{preset}.yaml"
        sh([*SLAM, "simulate", str(out), "--config", str(config), "--gnss", gnss, *extra])
    return out / "run.bag"


def false_closures(run: Path, truth: Path) -> tuple[int, int]:
    """(closures accepted, closures whose relative pose is off the truth by > FALSE_CLOSURE)."""
    report = json.loads((run / "run.json").read_text())
    closures = (report.get("loops") or {}).get("closures", [])
    if not closures:
        return 0, 0
    stamps = read_trajectory(run / "trajectory_tum.txt").stamps
    reference = read_trajectory(truth)
    false = 0
    for c in closures:
        a, b = (
            np.interp(stamps[k], reference.stamps, np.arange(len(reference.stamps)))
            for k in (c["i"], c["j"])
        )
        pa, pb = _pose(reference, a), _pose(reference, b)
        true_relative = np.linalg.inv(pa) @ pb
        x, y, z, *_ = c["relative_tum"]
        false += np.linalg.norm(true_relative[:3, 3] - [x, y, z]) > FALSE_CLOSURE
    return len(closures), int(false)


def _pose(trajectory, index: float) -> np.ndarray:
    """The reference pose at a fractional sample index (nearest sample: 200 Hz is fine)."""
    k = int(round(index))
    pose = np.eye(4)
    pose[:3, :3] = trajectory.orientations[k].as_matrix()
    pose[:3, 3] = trajectory.positions[k]
    return pose


def slam_run(bag: Path, out: Path, *extra: str) -> dict:
    sh([*SLAM, "run", str(bag), "--out", str(out), *extra])
    return json.loads((out / "run.json").read_text())


def plain_kiss(path: Path) -> np.ndarray:
    """Plain KISS-ICP's positions (its default config) on the scans our reader yields."""
    config = KISSConfig()
    config.mapping.voxel_size = config.data.max_range / 100  # what kiss_icp_pipeline does
    icp = KissICP(config)
    positions = []
    with open_source([path]) as source:
        for scan in source.records(["scan"]):
            times = scan.time if scan.time is not None else np.zeros(len(scan))
            icp.register_frame(scan.points, times)
            positions.append(icp.last_pose[:3, 3].copy())
    return np.array(positions)


def path_length(positions: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())


def accuracy(run: Path, truth: Path, align: str) -> dict:
    est = read_trajectory(run / "trajectory_tum.txt")
    return evaluate(est, read_trajectory(truth), EvaluationOptions(align=align)).summary()


def verdict(value: float, target: float | None) -> str:
    if target is None:
        return f"{value:7.3f}       "
    return f"{value:7.3f} {'ok ' if value <= target else 'NO '}{target:<4g}"


class Case(NamedTuple):
    """One accuracy case: the simulation it drives, its `slam run` flags, its alignment."""

    sim: str
    flags: list[str]
    align: str


@dataclass
class Bench:
    """What the tables share: the arguments, and the bags once simulated."""

    args: argparse.Namespace
    bags: dict[str, Path] = field(default_factory=dict)

    @property
    def out(self) -> Path:
        return self.args.out

    def folder(self, sim: str) -> Path:
        """Where the simulation `sim` is written."""
        return self.out / SIMULATIONS[sim][0]

    def bag(self, sim: str) -> Path:
        """The simulation's bag, simulated the first time a case asks for it."""
        if sim not in self.bags:
            _, preset, gnss = SIMULATIONS[sim]
            self.bags[sim] = simulate(
                self.folder(sim), preset, self.args.seconds, gnss, self.args.seed
            )
        return self.bags[sim]

    def truth(self, sim: str) -> Path:
        return self.folder(sim) / "reference_tum.txt"

    def ends(self, sim: str) -> list[str]:
        """The `slam run` flags that keep GNSS only outside the rows."""
        return ["--gnss-dropout", f"region:{self.folder(sim) / 'rows.geojson'}"]


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_run"))
    parser.add_argument(
        "--seconds", type=float, default=None, help="shorter drives (default: 130 m)"
    )
    parser.add_argument("--repeats", type=int, default=3, help="throughput pairs (median ratio)")
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="simulate every drive with this seed (another scene, vegetation and noise: drives "
        "the defaults were not tuned on); default: each simulator preset's own",
    )
    parser.add_argument(
        "--no-presets", dest="presets", action="store_false", help="skip the filter presets"
    )
    parser.add_argument(
        "--filters",
        nargs="+",
        metavar="PRESET",
        help="only these filter presets (default: every one in configs/filters; none: only the "
        "oracles)",
    )
    parser.add_argument(
        "--oracles",
        nargs="*",
        default=["ground", "vegetation"],
        metavar="CLASSES",
        help="after the presets, these simulated classes (comma-separated) removed exactly, by "
        "the simulator's labels: what a filter aiming at them costs when it is perfect; none: skip",
    )
    parser.add_argument(
        "--cases",
        nargs="*",
        choices=list(TARGETS),
        default=list(TARGETS),
        metavar="CASE",
        help="run only these cases (the presets then only on those of them in PRESET_CASES); "
        "none at all: throughput and KITTI only",
    )
    return parser.parse_args()


def accuracy_cases(bench: Bench) -> dict[str, Case]:
    """Every case of TARGETS, by name; writes the IMU case's config."""
    imu = str(bench.out / "imu_config.yaml")  # the opt-in IMU factors, for comparison
    Path(imu).write_text("imu: {enabled: true}\n")
    return {
        "row high, no GNSS": Case("row high", ["--no-gnss"], "start"),
        "row high, GNSS at row ends": Case("row high", bench.ends("row high"), "none"),
        "row high, RTK throughout": Case("row open", [], "none"),
        "row low, no GNSS": Case("row low", ["--no-gnss"], "start"),
        "serpentine high, no GNSS": Case("serpentine high", ["--no-gnss"], "start"),
        "serpentine high, GNSS at row ends": Case(
            "serpentine high", bench.ends("serpentine high"), "none"
        ),
        "serpentine high, no GNSS, IMU": Case(
            "serpentine high", ["--no-gnss", "--config", imu], "start"
        ),
    }


def accuracy_table(bench: Bench, cases: dict[str, Case]) -> dict[str, float]:
    """One line per case asked for, against its targets; returns each case's mean error."""
    print(
        f"{'case':34s} {'mean (m)':>16s} {'final (m)':>16s} {'per-s total':>16s} "
        f"{'GNSS used':>10s} {'closures (false)':>17s}"
    )
    means = {}
    for name, (sim, extra, align) in cases.items():
        if name not in bench.args.cases:
            continue
        run = bench.out / _slug(name)
        report = slam_run(bench.bag(sim), run, *extra)
        m = accuracy(run, bench.truth(sim), align)
        means[name] = m["global_error"]["mean"]
        found, false = false_closures(run, bench.truth(sim))
        mean, final, per_s = TARGETS[name]
        print(
            f"{name:34s} {verdict(m['global_error']['mean'], mean)} "
            f"{verdict(m['global_error']['final'], final)} "
            f"{verdict(m['per_second']['total'], per_s)} {report['gnss']['used']:>10d} "
            f"{found:>12d} ({false})"
        )
    print(
        "thesis, for reference: 1.048 m mean, ~2 m final, 0.034 m per second without GNSS; "
        "0.095 m mean with GNSS at the row ends"
    )
    return means


def preset_table(bench: Bench, cases: dict[str, Case], means: dict[str, float]) -> None:
    """Each filter preset's mean error against `none`'s on the PRESET_CASES asked for, then the
    exact removal of the --oracles classes by the simulator's labels."""
    args = bench.args
    names = args.filters or sorted(p.stem for p in (ROOT / "configs" / "filters").glob("*.yaml"))
    print(f"\nfilter presets against none (mean error; goal: at most {PRESET_COST:.0%} worse)")
    preset_cases = [c for c in PRESET_CASES if c in args.cases]
    print(f"{'preset':16s} " + " ".join(f"{c:>34s}" for c in preset_cases))

    def row(label: str, chain_of: Callable[[str], str | Path]) -> list[float]:
        """One line: the filter `chain_of(case)` on each case; returns its costs."""
        costs = [
            filter_cost(bench, name, cases[name], label, chain_of(name), means[name])
            for name in preset_cases
        ]
        cells = [f"{m:.3f} ({c:+.0%}) {'ok' if c <= PRESET_COST else 'NO'}" for m, c in costs]
        print(f"{label:16s} " + " ".join(f"{c:>34s}" for c in cells))
        return [c for _, c in costs]

    filter_presets = [n for n in names if n != "none"]
    if filter_presets:
        worst = max(max(row(preset, lambda _, p=preset: p)) for preset in filter_presets)
        print(
            f"worst preset cost: {worst:+.0%} (goal <= {PRESET_COST:.0%}: "
            f"{'met' if worst <= PRESET_COST else 'NOT met'})"
        )
    if args.oracles:
        print(
            "exact removal by the simulator's labels: what a perfect filter for these classes costs"
        )
    for classes in args.oracles:
        row(
            f"labels -{classes}",
            lambda name, c=classes: _oracle(bench.out, bench.folder(cases[name].sim), c),
        )


def filter_cost(
    bench: Bench, name: str, case: Case, label: str, chain: str | Path, unfiltered: float
) -> tuple[float, float]:
    """The filtered run's mean error on the case, and its cost against the unfiltered mean."""
    run = bench.out / f"{_slug(name)}_{_slug(label)}"
    slam_run(bench.bag(case.sim), run, *case.flags, "--filter", str(chain))
    mean = accuracy(run, bench.truth(case.sim), case.align)["global_error"]["mean"]
    return mean, mean / unfiltered - 1


def timed(command: list[str], cwd: Path) -> float:
    """Wall seconds of one whole process, start-up and outputs included."""
    t0 = time.perf_counter()
    subprocess.run(
        command, check=True, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    return time.perf_counter() - t0


def throughput_pair(bench: Bench, park: Path) -> tuple[float, float]:
    """Plain KISS-ICP's own command (`kiss_icp_pipeline`, its default config) and `slam run`
    (default config, no GNSS) on the whole bag, each as one process: their wall seconds."""
    topic = json.loads((park.parent / "meta.json").read_text())["topics"]["points"]
    kiss = Path(sys.executable).with_name("kiss_icp_pipeline")
    work = bench.out / "throughput_kiss"  # the pipeline writes its results/ here
    work.mkdir(parents=True, exist_ok=True)
    plain = timed([str(kiss), str(park), "--topic", topic], work)
    ours = timed([*SLAM, "run", str(park), "--out", str(bench.out / "throughput"), "--no-gnss",
                  "--force"], ROOT)  # fmt: skip
    return plain, ours


def throughput_pairs(bench: Bench) -> None:
    """Plain KISS-ICP and `slam run` alternate on the same bag in the same run, whole process
    against whole process; then the same pairs while a busy process shares the cores."""
    if bench.args.repeats <= 0:
        return
    park = bench.bag("row high")  # the park is simulated only when it is timed
    scans = json.loads((park.parent / "meta.json").read_text())["counts"]["scans"]
    duration = scans * 0.1  # s of recording at 10 Hz
    for loaded in (False, True):
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if loaded else None
        try:
            pairs = [throughput_pair(bench, park) for _ in range(bench.args.repeats)]
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        label = "with a busy process" if loaded else "quiet"
        for k, (plain, ours) in enumerate(pairs):
            print(
                f"throughput pair {k + 1} ({label}, {scans} scans): kiss_icp_pipeline {plain:6.1f} s, "
                f"slam run {ours:6.1f} s"
            )
        ratio = statistics.median(p / o for p, o in pairs)
        goal = 0.8 if loaded else 1.0
        realtime = duration / statistics.median(o for _, o in pairs)
        print(
            f"slam run / plain KISS-ICP throughput ({label}): {ratio:.2f}x (goal >= {goal:g}: "
            f"{'met' if ratio >= goal else 'NOT met'}); slam run {realtime:.2f}x real time"
            + ("" if loaded else f" (goal >= 2: {'met' if realtime >= 2 else 'NOT met'})")
        )


def kitti_check(out: Path) -> None:
    """The real KITTI drive: its real-time factor, and its path length against plain KISS-ICP's."""
    if not KITTI.is_dir():
        print(f"KITTI drive not found at {KITTI}: skipped")
        return
    drive = out / "kitti" / "2011_09_26" / "2011_09_26_drive_0005_sync"
    if not drive.is_dir():
        sh(["bash", str(KITTI / "expand.sh"), str(out / "kitti")])
    t0 = time.perf_counter()
    report = slam_run(drive, out / "kitti_run")
    wall = time.perf_counter() - t0  # the whole command
    ours = read_trajectory(out / "kitti_run" / "trajectory_tum.txt").positions
    plain_positions = plain_kiss(drive)
    duration = report["counts"]["nodes"] * 0.1  # s of recording at 10 Hz
    la, lb = path_length(ours), path_length(plain_positions)
    diff = abs(la - lb) / lb
    print(
        f"KITTI 2011_09_26_drive_0005 ({report['counts']['nodes']} scans, {duration:.1f} s): the "
        f"whole command {wall:.1f} s, {duration / wall:.2f}x real time (goal >= 1.5: "
        f"{'met' if duration / wall >= 1.5 else 'NOT met'}); path {la:.2f} m vs "
        f"plain KISS-ICP {lb:.2f} m ({diff:.2%}, goal <= 2%: {'met' if diff <= 0.02 else 'NOT met'})"
    )
    print(f"KITTI top-down map: {out / 'kitti_run' / 'map_topdown.png'}")


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)  # the IMU case's config is written first
    bench = Bench(args)
    cases = accuracy_cases(bench)
    means = accuracy_table(bench, cases)
    if args.presets and any(c in args.cases for c in PRESET_CASES):
        preset_table(bench, cases, means)
    throughput_pairs(bench)
    kitti_check(args.out)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def _oracle(out: Path, sim: Path, classes: str) -> Path:
    """A filter config dropping the simulation's points of `classes` (comma-separated)."""
    path = out / f"labels_{_slug(classes)}_{sim.name}.yaml"
    drop = [c.strip() for c in classes.split(",")]
    oracle = {"name": "labels", "file": str(sim / "labels.npz"), "drop": drop}
    path.write_text(yaml.safe_dump({"filters": [oracle]}))
    return path


if __name__ == "__main__":
    main()
