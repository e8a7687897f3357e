#!/usr/bin/env python3
"""The 2D commands on the seed studies' simulated scenes, end to end through the command line:
makes the pictures of docs/2d_mapping.md and prints each result against its truth.

  python scripts/docs_2d.py [--out docs/images] [--work /tmp/solarslam_2d]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from slam.outputs.ply import read_map_ply  # noqa: E402
from slam.planar.laser_input import write_laser_csv  # noqa: E402
from slam.sim.planar.floor_plan import PlanarScanner, distance_to_plan  # noqa: E402
from slam.sim.planar.laser_bag import simulate_laser_bag  # noqa: E402
from slam.sim.planar.scenes import (  # noqa: E402
    NESTS,
    ROOM_SCANNER,
    ROOM_SIZE,
    layer_scans,
    office,
    office_drive,
    study_room,
    write_layer_files,
    ydlidar,
)


def slam(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "slam", *args], check=True)


def map2d_case(work: Path) -> tuple[Path, str]:
    bag = work / "office.bag"
    scanner = PlanarScanner(increment=np.deg2rad(0.5), noise=0.01, range_max=10)
    _, made = simulate_laser_bag(bag, office(), office_drive(0.5), scanner, seed=1)
    out = work / "map2d"
    slam("map2d", str(bag), "--out", str(out))
    report = json.loads((out / "map2d.json").read_text())
    kept, _ = read_map_ply(out / "map2d_points.ply")
    on_walls = float(np.mean(distance_to_plan(kept, office()) < 0.03))
    c, s = report["counts"], report["scores"]
    line = (
        f"map2d: {c['scans']} scans, {c['valid']}/{c['beams']} beams valid, "
        f"{made['spurious']} spurious returns simulated, {c['noise']} dropped by DBSCAN; "
        f"{100 * on_walls:.2f}% of the map within 3 cm of the walls; silhouette "
        f"{s['silhouette']:.3f}, Calinski-Harabasz {s['calinski_harabasz']:.0f}, "
        f"Davies-Bouldin {s['davies_bouldin']:.3f}"
    )
    return out, line


def room_case(work: Path) -> tuple[Path, str]:
    rng = np.random.default_rng(0)
    scanner = ydlidar()
    ranges = scanner.scan(study_room(), np.array([*ROOM_SCANNER, 0.0]), rng)
    ok = np.isfinite(ranges)
    a = scanner.angles[ok]
    csv = work / "room.csv"
    write_laser_csv(csv, np.column_stack([ranges[ok] * np.cos(a), ranges[ok] * np.sin(a)]))
    out = work / "room"
    slam("room", str(csv), "--out", str(out))
    report = json.loads((out / "room.json").read_text())
    got = sorted(report["dimensions_m"])
    want = sorted(ROOM_SIZE)
    errors = [100 * (g - w) / w for g, w in zip(got, want, strict=True)]
    line = (
        f"room: {got[0]:.3f} x {got[1]:.3f} m against {want[0]} x {want[1]} m "
        f"({errors[0]:+.2f}%, {errors[1]:+.2f}%); gaps "
        + ", ".join(f"{g['length_m']:.2f} m" for w in report["walls"] for g in w["gaps"])
    )
    return out, line


def layers_case(work: Path) -> tuple[Path, str]:
    heights = [round(0.01 * k, 3) for k in range(25)]
    scans, _ = layer_scans(heights, moved=True, seed=1)
    files, walls = write_layer_files(work, scans)
    out = work / "layers"
    slam(
        "layers",
        *map(str, files),
        "--height-step",
        "0.01",
        "--wall-map",
        str(walls),
        "--out",
        str(out),
    )
    report = json.loads((out / "layers.json").read_text())
    objects = sorted(report["objects"], key=lambda o: o["centre"][0])
    parts = []
    for obj, nest in zip(objects, NESTS, strict=False):
        worst = max(abs(p["radius_m"] - nest.radius) for p in obj["per_layer"])
        parts.append(
            f"r {1000 * obj['median_radius_m']:.1f} mm (true {1000 * nest.radius:.0f}, worst "
            f"layer {1000 * worst:.1f} mm off) over {obj['height_from']:.2f}-"
            f"{obj['height_to']:.2f} m (true {nest.bottom:.2f}-{nest.top:.2f})"
        )
    return out, f"layers: {len(objects)} objects: " + "; ".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--work", type=Path, default=Path("/tmp/solarslam_2d"))
    args = parser.parse_args()
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    args.out.mkdir(parents=True, exist_ok=True)
    pictures = {  # what each command wrote -> the docs' name for it
        "map2d": {"map2d.png": "map2d.png", "occupancy.png": "map2d_occupancy.png"},
        "room": {"room.png": "room.png"},
        "layers": {"layers.png": "layers.png"},
    }
    for case in (map2d_case, room_case, layers_case):
        out, line = case(args.work)
        for written, name in pictures[out.name].items():
            shutil.copy(out / written, args.out / name)
        print(line)


if __name__ == "__main__":
    main()
