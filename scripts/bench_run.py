"""The mapper's targets, measured on the simulator (1024 columns) and on the real KITTI drive
from ../shared.

Issue 6: a 130 m row in high vegetation (no GNSS, GNSS only at the row ends, RTK throughout).
Issue 7: the row in low vegetation without GNSS; the serpentine in high vegetation (two corridors
and a return, a loop) without GNSS, where loop closures must be found and none false, and with
GNSS only at the row ends; every filter preset against `none` on the issue 7 drives; throughput
against plain KISS-ICP on the same bag in the same run; KITTI's real-time factor and path length.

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
from pathlib import Path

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


def plain_kiss(path: Path, limit: int | None = None) -> tuple[float, np.ndarray]:
    """Plain KISS-ICP (its default config) on the scans our reader yields: scans/s including
    reading, and its positions."""
    config = KISSConfig()
    config.mapping.voxel_size = config.data.max_range / 100  # what kiss_icp_pipeline does
    icp = KissICP(config)
    positions = []
    start = time.perf_counter()
    with open_source([path]) as source:
        for i, scan in enumerate(source.records(["scan"])):
            if limit is not None and i >= limit:
                break
            times = scan.time if scan.time is not None else np.zeros(len(scan))
            icp.register_frame(scan.points, times)
            positions.append(icp.last_pose[:3, 3].copy())
    return len(positions) / (time.perf_counter() - start), np.array(positions)


def path_length(positions: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())


def accuracy(run: Path, truth: Path, align: str) -> dict:
    est = read_trajectory(run / "trajectory_tum.txt")
    return evaluate(est, read_trajectory(truth), EvaluationOptions(align=align)).summary()


def verdict(value: float, target: float | None) -> str:
    if target is None:
        return f"{value:7.3f}       "
    return f"{value:7.3f} {'ok ' if value <= target else 'NO '}{target:<4g}"


def main() -> None:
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
    args = parser.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)  # the IMU case's config is written first
    sims = {
        "row high": out / "sim_park",
        "row open": out / "sim_open",
        "row low": out / "sim_row_low",
        "serpentine high": out / "sim_serpentine_high",
    }
    presets = {"row high": "row_high", "row open": "row_high", "row low": "row_low"}
    bags: dict[str, Path] = {}

    def bag(sim: str) -> Path:
        """The simulation's bag, simulated the first time a case asks for it."""
        if sim not in bags:
            bags[sim] = simulate(sims[sim], presets.get(sim, "serpentine_high"), args.seconds,
                                 "open" if sim == "row open" else "park", args.seed)  # fmt: skip
        return bags[sim]

    def ends(sim: str) -> list[str]:
        return ["--gnss-dropout", f"region:{sims[sim] / 'rows.geojson'}"]

    imu = str(out / "imu_config.yaml")  # the opt-in IMU factors, for comparison
    Path(imu).write_text("imu: {enabled: true}\n")
    cases = {  # name: (simulation, slam run flags, evaluation alignment)
        "row high, no GNSS": ("row high", ["--no-gnss"], "start"),
        "row high, GNSS at row ends": ("row high", ends("row high"), "none"),
        "row high, RTK throughout": ("row open", [], "none"),
        "row low, no GNSS": ("row low", ["--no-gnss"], "start"),
        "serpentine high, no GNSS": ("serpentine high", ["--no-gnss"], "start"),
        "serpentine high, GNSS at row ends": ("serpentine high", ends("serpentine high"), "none"),
        "serpentine high, no GNSS, IMU": (
            "serpentine high",
            ["--no-gnss", "--config", imu],
            "start",
        ),
    }
    print(
        f"{'case':34s} {'mean (m)':>16s} {'final (m)':>16s} {'per-s total':>16s} "
        f"{'GNSS used':>10s} {'closures (false)':>17s}"
    )
    reports, means = {}, {}
    for name, (sim, extra, align) in cases.items():
        if name not in args.cases:
            continue
        run = out / _slug(name)
        reports[name] = slam_run(bag(sim), run, *extra)
        truth = sims[sim] / "reference_tum.txt"
        m = accuracy(run, truth, align)
        means[name] = m["global_error"]["mean"]
        found, false = false_closures(run, truth)
        mean, final, per_s = TARGETS[name]
        print(
            f"{name:34s} {verdict(m['global_error']['mean'], mean)} "
            f"{verdict(m['global_error']['final'], final)} "
            f"{verdict(m['per_second']['total'], per_s)} {reports[name]['gnss']['used']:>10d} "
            f"{found:>12d} ({false})"
        )
    print(
        "thesis, for reference: 1.048 m mean, ~2 m final, 0.034 m per second without GNSS; "
        "0.095 m mean with GNSS at the row ends"
    )

    if args.presets and any(c in args.cases for c in PRESET_CASES):
        names = args.filters or sorted(
            p.stem for p in (ROOT / "configs" / "filters").glob("*.yaml")
        )
        print(f"\nfilter presets against none (mean error; goal: at most {PRESET_COST:.0%} worse)")
        preset_cases = [c for c in PRESET_CASES if c in args.cases]
        print(f"{'preset':16s} " + " ".join(f"{c:>34s}" for c in preset_cases))

        def cost(name: str, label: str, chain: str | Path) -> tuple[float, float]:
            """The filtered run's mean error against none's, on the case `name`."""
            sim, extra, align = cases[name]
            run = out / f"{_slug(name)}_{_slug(label)}"
            slam_run(bag(sim), run, *extra, "--filter", str(chain))
            mean = accuracy(run, sims[sim] / "reference_tum.txt", align)["global_error"]["mean"]
            return mean, mean / means[name] - 1

        def row(label: str, chain_of: Callable[[str], str | Path]) -> list[float]:
            costs = [cost(name, label, chain_of(name)) for name in preset_cases]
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
                "exact removal by the simulator's labels: what a perfect filter for these classes "
                "costs"
            )
        for classes in args.oracles:
            row(f"labels -{classes}", lambda name, c=classes: _oracle(out, sims[cases[name][0]], c))

    # Throughput on the same bag, in the same run: plain KISS-ICP and `slam run` alternate on the
    # first 600 scans, `slam run` measured by its own report (reading included in both).
    limit = 600
    ratios = []
    for k in range(args.repeats):  # the park is simulated only when it is timed
        park = bag("row high")
        plain, _ = plain_kiss(park, limit)
        report = slam_run(
            park, out / "throughput", "--no-gnss", "--config", str(_limit_config(out, limit))
        )
        ours = report["counts"]["nodes"] / report["seconds"]["wall_before_outputs"]
        ratios.append(ours / plain)
        print(
            f"throughput pair {k + 1}: plain KISS-ICP {plain:5.1f} scans/s, slam run {ours:5.1f} scans/s"
        )
    if ratios:
        ratio = statistics.median(ratios)
        print(
            f"slam run / plain KISS-ICP throughput: {ratio:.2f}x (goal >= 0.8: {'met' if ratio >= 0.8 else 'NOT met'})"
        )

    if KITTI.is_dir():
        drive = out / "kitti" / "2011_09_26" / "2011_09_26_drive_0005_sync"
        if not drive.is_dir():
            sh(["bash", str(KITTI / "expand.sh"), str(out / "kitti")])
        report = slam_run(drive, out / "kitti_run")
        ours = read_trajectory(out / "kitti_run" / "trajectory_tum.txt").positions
        _, plain_positions = plain_kiss(drive)
        rtf = report["real_time_factor"]
        la, lb = path_length(ours), path_length(plain_positions)
        diff = abs(la - lb) / lb
        print(
            f"KITTI 2011_09_26_drive_0005 ({report['counts']['nodes']} scans): real-time factor "
            f"{rtf:.2f} ({'faster' if rtf < 1 else 'SLOWER'} than real time); path {la:.2f} m vs "
            f"plain KISS-ICP {lb:.2f} m ({diff:.2%}, goal <= 2%: {'met' if diff <= 0.02 else 'NOT met'})"
        )
        print(f"KITTI top-down map: {out / 'kitti_run' / 'map_topdown.png'}")
    else:
        print(f"KITTI drive not found at {KITTI}: skipped")


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def _oracle(out: Path, sim: Path, classes: str) -> Path:
    """A filter config dropping the simulation's points of `classes` (comma-separated)."""
    path = out / f"labels_{_slug(classes)}_{sim.name}.yaml"
    drop = [c.strip() for c in classes.split(",")]
    oracle = {"name": "labels", "file": str(sim / "labels.npz"), "drop": drop}
    path.write_text(yaml.safe_dump({"filters": [oracle]}))
    return path


def _limit_config(out: Path, scans: int) -> Path:
    """A config that stops `slam run` after `scans` scans, for the paired throughput runs."""
    path = out / "throughput_config.yaml"
    path.write_text(f"input:\n  max_scans: {scans}\n")
    return path


if __name__ == "__main__":
    main()
