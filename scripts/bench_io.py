#!/usr/bin/env python3
"""Reader throughput and memory: `slam.io` against plain rosbags `AnyReader` deserialization.

Writes bags of Ouster-style 64×1024 clouds (48-byte points with t, ring, reflectivity, range), then
measures in the same run:
  * scans/s and points/s through our reader vs. AnyReader.messages + deserialize (goal: ≤ 20% overhead);
  * peak RSS while streaming a bag and one ten times longer, each in a fresh process (goal: ≤ 1.2×).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from slam.io.bag_writer import BagWriter  # noqa: E402
from slam.sim.lidar import OUSTER_POINT  # noqa: E402


def ouster_cloud(rng: np.random.Generator, beams: int = 64, columns: int = 1024) -> np.ndarray:
    pts = np.zeros(beams * columns, OUSTER_POINT)
    elev = np.repeat(np.deg2rad(np.linspace(16.6, -16.6, beams)), columns)
    azim = np.tile(np.linspace(0, 2 * np.pi, columns, endpoint=False), beams)
    r = rng.uniform(1.0, 60.0, pts.size)
    r[rng.random(pts.size) < 0.1] = 0  # no return
    pts["x"] = r * np.cos(elev) * np.cos(azim)
    pts["y"] = r * np.cos(elev) * np.sin(azim)
    pts["z"] = r * np.sin(elev)
    pts["intensity"] = rng.uniform(0, 1000, pts.size)
    pts["t"] = np.tile(np.arange(columns) * (100_000_000 // columns), beams)
    pts["ring"] = np.repeat(np.arange(beams), columns)
    pts["range"] = (r * 1000).astype(np.uint32)
    return pts


def write_bag(path: Path, fmt: str, scans: int, columns: int) -> None:
    rng = np.random.default_rng(0)
    clouds = [ouster_cloud(rng, columns=columns) for _ in range(4)]
    with BagWriter(path, fmt) as writer:
        for k in range(scans):
            writer.write_cloud(
                "/ouster/points", 1_700_000_000.0 + 0.1 * k, "os_sensor", clouds[k % 4]
            )


def plain_anyreader(path: Path) -> tuple[int, int]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    scans = points = 0
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, conn.msgtype)
            scans += 1
            points += msg.width * msg.height
    return scans, points


def ours(path: Path) -> tuple[int, int]:
    from slam.io import open_source

    scans = points = 0
    with open_source([path]) as source:
        for scan in source.records(["scan"]):
            scans += 1
            points += len(scan)
    return scans, points


def paired_timing(path: Path, repeats: int) -> tuple[float, float, float, int, int]:
    """Best plain and ours times, and the median of the per-repeat ratios (runs alternate, so drift
    on a shared machine hits both alike)."""
    plain_times, our_times = [], []
    for _ in range(repeats):
        for fn, times in ((plain_anyreader, plain_times), (ours, our_times)):
            t0 = time.perf_counter()
            scans, points = fn(path)
            times.append(time.perf_counter() - t0)
            if fn is ours:
                n_ours, p_ours = scans, points
            else:
                n_plain = scans
    ratio = float(np.median(np.array(our_times) / np.array(plain_times)))
    assert n_plain == n_ours
    return min(plain_times), min(our_times), ratio, n_ours, p_ours


def peak_rss_mb(path: Path, which: str) -> float:
    """Peak RSS of a fresh process that streams the bag with `which` reader."""
    code = (
        f"import sys, resource; sys.path.insert(0, {str(ROOT)!r}); sys.argv=['x']\n"
        f"import scripts.bench_io as b\n"
        f"b.{which}(__import__('pathlib').Path({str(path)!r}))\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--scans", type=int, default=40, help="scans in the short bag (the long one has 10×)"
    )
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--formats", default="ros1,ros2-mcap,ros2-sqlite3")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_io_") as tmp:
        for fmt in args.formats.split(","):
            short = Path(tmp) / f"short_{fmt}" if fmt != "ros1" else Path(tmp) / "short.bag"
            long = Path(tmp) / f"long_{fmt}" if fmt != "ros1" else Path(tmp) / "long.bag"
            write_bag(short, fmt, args.scans, args.columns)
            t_plain, t_ours, ratio, n, p_ours = paired_timing(short, args.repeats)
            assert n == args.scans
            write_bag(long, fmt, args.scans * 10, args.columns)
            rss = {
                "plain_short": peak_rss_mb(short, "plain_anyreader"),
                "ours_short": peak_rss_mb(short, "ours"),
                "ours_long": peak_rss_mb(long, "ours"),
            }
            row = {
                "format": fmt,
                "scans": n,
                "plain_scans_per_s": n / t_plain,
                "ours_scans_per_s": n / t_ours,
                "ours_points_per_s": p_ours / t_ours,
                "overhead": ratio - 1.0,
                **{f"rss_{k}_mb": v for k, v in rss.items()},
                "rss_long_over_short": rss["ours_long"] / rss["ours_short"],
            }
            results.append(row)
            for p in (short, long):
                subprocess.run(["rm", "-rf", str(p)], check=True)
    print(
        f"{'format':13} {'plain scans/s':>13} {'ours scans/s':>12} {'ours Mpts/s':>11} {'overhead':>9} "
        f"{'RSS short':>9} {'RSS 10x':>8} {'ratio':>6}"
    )
    for r in results:
        print(
            f"{r['format']:13} {r['plain_scans_per_s']:13.1f} {r['ours_scans_per_s']:12.1f} "
            f"{r['ours_points_per_s'] / 1e6:11.2f} {r['overhead']:+9.1%} {r['rss_ours_short_mb']:7.0f}MB "
            f"{r['rss_ours_long_mb']:6.0f}MB {r['rss_long_over_short']:6.2f}"
        )
    print(
        f"goals: overhead <= +20% ({'met' if all(r['overhead'] <= 0.2 for r in results) else 'NOT met'}), "
        f"RSS ratio <= 1.2 ({'met' if all(r['rss_long_over_short'] <= 1.2 for r in results) else 'NOT met'})"
    )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
