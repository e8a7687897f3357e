"""The mapper's targets (issue 6), measured: accuracy on a simulated 130 m row in high vegetation
(no GNSS, GNSS only at the row ends, RTK throughout), throughput against plain KISS-ICP on the same
bag in the same run, and the real KITTI drive from ../shared (real-time factor, path length
against plain KISS-ICP, the top-down map).

    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run            # about 15 minutes
    .venv/bin/python scripts/bench_run.py --out /tmp/bench_run --seconds 40   # a quick look
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP

from evaluation.evaluate import EvaluationOptions, evaluate
from evaluation.files import read_trajectory
from slam.io.open_source import open_source

ROOT = Path(__file__).resolve().parents[1]
SLAM = [sys.executable, "-m", "slam"]
KITTI = ROOT.parent / "shared" / "data" / "kitti_raw_2011_09_26_drive_0005"
TARGETS = {  # case: (mean, final, per-second total), metres; None = no target
    "no GNSS": (0.30, 0.50, 0.03),
    "GNSS at the row ends": (0.10, None, None),
    "RTK throughout": (0.03, None, None),
}


def sh(args: list[str]) -> None:
    subprocess.run(args, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def simulate(out: Path, seconds: float | None, gnss: str) -> Path:
    if not (out / "meta.json").exists():
        extra = ["--seconds", str(seconds)] if seconds else []
        preset = ROOT / "configs" / "simulator" / "row_high.yaml"
        sh([*SLAM, "simulate", str(out), "--config", str(preset), "--gnss", gnss, *extra])
    return out / "run.bag"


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
    args = parser.parse_args()
    out = args.out
    park = simulate(out / "sim_park", args.seconds, "park")
    open_sky = simulate(out / "sim_open", args.seconds, "open")

    cases = {
        "no GNSS": (park, ["--no-gnss"], "start"),
        "GNSS at the row ends": (
            park,
            ["--gnss-dropout", f"region:{out / 'sim_park' / 'rows.geojson'}"],
            "none",
        ),
        "RTK throughout": (open_sky, [], "none"),
    }
    print(
        f"{'case':24s} {'mean (m)':>16s} {'final (m)':>16s} {'per-s total':>16s} {'GNSS used':>10s}"
    )
    reports = {}
    for name, (bag, extra, align) in cases.items():
        run = out / name.replace(" ", "_")
        reports[name] = slam_run(bag, run, *extra)
        m = accuracy(run, bag.parent / "reference_tum.txt", align)
        mean, final, per_s = TARGETS[name]
        print(
            f"{name:24s} {verdict(m['global_error']['mean'], mean)} "
            f"{verdict(m['global_error']['final'], final)} "
            f"{verdict(m['per_second']['total'], per_s)} {reports[name]['gnss']['used']:>10d}"
        )
    print(
        "thesis, for reference: 1.048 m mean, ~2 m final, 0.034 m per second without GNSS; "
        "0.095 m mean with GNSS at the row ends"
    )

    # Throughput on the same bag, in the same run: plain KISS-ICP and `slam run` alternate on the
    # first 600 scans, `slam run` measured by its own report (reading included in both).
    limit = 600
    ratios = []
    for k in range(args.repeats):
        plain, _ = plain_kiss(park, limit)
        report = slam_run(
            park, out / "throughput", "--no-gnss", "--config", str(_limit_config(out, limit))
        )
        ours = report["counts"]["nodes"] / report["seconds"]["wall_before_outputs"]
        ratios.append(ours / plain)
        print(
            f"throughput pair {k + 1}: plain KISS-ICP {plain:5.1f} scans/s, slam run {ours:5.1f} scans/s"
        )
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


def _limit_config(out: Path, scans: int) -> Path:
    """A config that stops `slam run` after `scans` scans, for the paired throughput runs."""
    path = out / "throughput_config.yaml"
    path.write_text(f"input:\n  max_scans: {scans}\n")
    return path


if __name__ == "__main__":
    main()
