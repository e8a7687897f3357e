#!/usr/bin/env python3
"""Filter speed (ms per scan) on 64×1024 simulated scans and on the real KITTI scans in ../shared,
with Open3D's segment_plane(0.1, 3, 1000), cluster_dbscan and remove_statistical_outlier and
Patchwork++ as baselines measured in the same run, and DBSCAN's noise agreement with Open3D.

Goals: ransac_ground ≥ 10× faster than segment_plane and within 2× of Patchwork++; dbscan ≥ 10×
faster than Open3D's with ≥ 99% the same noise points; panel_pole under 25 ms per 64×1024 scan;
the panel_pole preset chain faster than the sensor (10 Hz).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import open3d as o3d  # noqa: E402

from frontends.chain import build_chain  # noqa: E402
from frontends.clustering import dbscan_noise  # noqa: E402
from frontends.registry import get_filter  # noqa: E402
from slam.io import Scan, open_source  # noqa: E402
from slam.sim.config import SimConfig  # noqa: E402
from slam.sim.simulation import simulate  # noqa: E402

KITTI = ROOT.parent / "shared" / "data" / "kitti_raw_2011_09_26_drive_0005"


def ms_per_scan(fn: Callable[[Scan], object], scans: list[Scan]) -> float:
    fn(scans[0])  # warm-up (numba compiles, caches fill)
    t0 = time.perf_counter()
    for s in scans:
        fn(s)
    return 1e3 * (time.perf_counter() - t0) / len(scans)


def o3d_cloud(scan: Scan) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan.points))


def simulated_scans(n: int, level: str) -> list[Scan]:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = SimConfig.model_validate(
            {"vegetation": {"level": level}, "drive": {"seconds": n / 10 + 0.05, "start_x": 5.0}}
        )
        result = simulate(cfg, Path(tmp))
        with open_source([result.bag]) as source:
            return [s for s in source.records(["scan"]) if isinstance(s, Scan)]


def kitti_scans(n: int) -> list[Scan]:
    if not KITTI.is_dir():
        return []
    with open_source([KITTI]) as source:
        out = []
        for s in source.records(["scan"]):
            out.append(s)
            if len(out) == n:
                break
        return out


def bench(name: str, scans: list[Scan], mount_height: float) -> dict[str, float]:
    rows: dict[str, float] = {}
    o3d_clouds = {id(s): o3d_cloud(s) for s in scans}
    rows["o3d segment_plane(0.1, 3, 1000)"] = ms_per_scan(
        lambda s: o3d_clouds[id(s)].segment_plane(0.1, 3, 1000), scans
    )
    rows["o3d cluster_dbscan(0.3, 10)"] = ms_per_scan(
        lambda s: o3d_clouds[id(s)].cluster_dbscan(0.3, 10), scans
    )
    rows["o3d remove_statistical_outlier(20, 2)"] = ms_per_scan(
        lambda s: o3d_clouds[id(s)].remove_statistical_outlier(20, 2.0), scans
    )
    pw = get_filter("patchwork", {"sensor_height": mount_height})
    rows["patchwork++"] = ms_per_scan(pw, scans)
    for f in ("none", "crop", "min_height", "voxel", "statistical_outlier", "dbscan"):
        rows[f] = ms_per_scan(get_filter(f), scans)
    rows["ransac_ground"] = ms_per_scan(get_filter("ransac_ground"), scans)
    rows["panel_pole"] = ms_per_scan(
        get_filter("panel_pole", {"mount_height": mount_height}), scans
    )
    chain = build_chain(None, ROOT / "configs" / "filters" / "panel_pole.yaml")
    rows["panel_pole preset chain"] = ms_per_scan(chain, scans)
    ground_ours = [~get_filter("ransac_ground")(s) for s in scans]
    ground_pw = [~pw(s) for s in scans]
    rows["ransac_ground vs patchwork++ ground F1 (%)"] = 100 * float(
        np.mean(
            [
                2 * (a & b).sum() / max(a.sum() + b.sum(), 1)
                for a, b in zip(ground_ours, ground_pw, strict=True)
            ]
        )
    )
    agree = [
        np.mean(
            dbscan_noise(s.points, 0.3, 10)
            == (np.asarray(o3d_clouds[id(s)].cluster_dbscan(0.3, 10)) < 0)
        )
        for s in scans[:5]
    ]
    rows["dbscan noise agreement with o3d (%)"] = 100 * float(np.min(agree))
    print(f"\n{name}: {len(scans)} scans, {np.mean([len(s) for s in scans]):.0f} points each")
    for k, v in rows.items():
        print(f"  {k:42} {v:9.2f}" + ("" if "(%)" in k else " ms"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scans", type=int, default=20)
    args = parser.parse_args()
    results = {
        "simulated (low vegetation, 64×1024)": bench(
            "simulated (low vegetation, 64×1024)", simulated_scans(args.scans, "low"), 1.0
        )
    }
    results["simulated (high vegetation, 64×1024)"] = bench(
        "simulated (high vegetation, 64×1024)", simulated_scans(args.scans, "high"), 1.0
    )
    kitti = kitti_scans(args.scans)
    if kitti:
        results["KITTI 2011_09_26_drive_0005"] = bench(
            "KITTI 2011_09_26_drive_0005 (HDL-64E)", kitti, 1.73
        )
    print("\ngoals")
    for name, r in results.items():
        sim = "simulated" in name
        checks = [
            (
                f"ransac_ground {r['o3d segment_plane(0.1, 3, 1000)'] / r['ransac_ground']:.1f}x faster than segment_plane (>= 10)",
                r["o3d segment_plane(0.1, 3, 1000)"] / r["ransac_ground"] >= 10,
            ),
            (
                f"ransac_ground {r['ransac_ground'] / r['patchwork++']:.2f}x Patchwork++'s time (<= 2)",
                r["ransac_ground"] <= 2 * r["patchwork++"],
            ),
            (
                f"dbscan {r['o3d cluster_dbscan(0.3, 10)'] / r['dbscan']:.1f}x faster than Open3D (>= 10)",
                r["o3d cluster_dbscan(0.3, 10)"] / r["dbscan"] >= 10,
            ),
            (
                f"dbscan noise agreement {r['dbscan noise agreement with o3d (%)']:.2f}% (>= 99)",
                r["dbscan noise agreement with o3d (%)"] >= 99,
            ),
        ]
        if sim:
            checks += [
                (f"panel_pole {r['panel_pole']:.1f} ms (< 25)", r["panel_pole"] < 25),
                (
                    f"panel_pole chain {r['panel_pole preset chain']:.1f} ms (< 100, the 10 Hz sensor)",
                    r["panel_pole preset chain"] < 100,
                ),
            ]
        for text, ok in checks:
            print(f"  [{name}] {text}: {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
