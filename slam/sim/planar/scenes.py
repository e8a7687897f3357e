"""The seed studies' scenes, for the tests, the docs' pictures and anyone trying the commands:
the YDLIDAR study's room, a two-room office for the Scout Mini pipeline, and a swiftlet-house
wall with half-cup nests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slam.planar.laser_input import write_laser_csv
from slam.sim.planar.floor_plan import FloorPlan, PlanarScanner, box
from slam.sim.planar.laser_bag import LaserDrive

ROOM_SIZE = (5.76, 4.95)  # m, the YDLIDAR study's room
WINDOW = (1.5, 2.7)  # m along the room's top wall: glass, no returns
ROOM_SCANNER = np.array([2.3, 2.1])  # where the scanner stands


def study_room() -> FloorPlan:
    """The room with a window in its top wall, a cabinet and a round bin."""
    w, h = ROOM_SIZE
    walls = [[0, 0, w, 0], [w, 0, w, h], [w, h, WINDOW[1], h], [WINDOW[0], h, 0, h], [0, h, 0, 0]]
    return FloorPlan(np.vstack([walls, box(4.5, 0.3, 5.4, 1.0)]), [[1.0, 1.0, 0.25]])


def ydlidar(noise: float = 0.01) -> PlanarScanner:
    """A YDLIDAR-like scanner: 0.5° steps, 12 m."""
    return PlanarScanner(increment=np.deg2rad(0.5), noise=noise, range_max=12)


def office() -> FloorPlan:
    """Two 4 × 5 m rooms joined by a door, with a pillar."""
    walls = list(box(0, 0, 8, 5)) + [[4, 0, 4, 2], [4, 3, 4, 5]]
    return FloorPlan(np.array(walls), [[6.5, 1.5, 0.3]])


def office_drive(speed: float = 0.8) -> LaserDrive:
    return LaserDrive(np.array([[1, 1], [3, 1], [3, 2.5], [6, 2.5], [6, 4]]), speed=speed)


NEST_WALL_Y = 0.8  # m: the nest wall, with side walls for ICP to hold on to
NEST_WALLS = np.array([[-1.2, 0.8, 1.2, 0.8], [1.2, 0.8, 1.2, -0.6], [-1.2, -0.6, -1.2, 0.8]])


@dataclass
class Nest:
    """A half-cup on the wall: its centre along the wall, radius, and height range (m)."""

    x: float
    radius: float
    bottom: float
    top: float


NESTS = [Nest(-0.6, 0.030, 0.04, 0.16), Nest(0.0, 0.050, 0.06, 0.18), Nest(0.6, 0.070, 0.02, 0.20)]


def nest_layer(height: float, nests: list[Nest] = NESTS) -> FloorPlan:
    """The wall as a 2D scanner at `height` sees it: each nest there a circle centred on it."""
    cups = [[n.x, NEST_WALL_Y, n.radius] for n in nests if n.bottom <= height <= n.top]
    return FloorPlan(NEST_WALLS, cups)


def layer_scans(
    heights: list[float], moved: bool, seed: int = 0
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """One 0.1°, 1 mm-noise scan per height in the scanner's frame; with `moved`, the scanner
    is set down a little off (±2 cm, ±0.6°) for each layer. Also the true poses."""
    rng = np.random.default_rng(seed)
    scanner = PlanarScanner(increment=np.deg2rad(0.1), noise=0.001, range_max=5)
    scans, poses = [], []
    for h in heights:
        pose = rng.normal(0, [0.02, 0.02, 0.01]) if moved else np.zeros(3)
        ranges = scanner.scan(nest_layer(h), pose, rng)
        ok = np.isfinite(ranges)
        a = scanner.angles[ok]
        scans.append(np.column_stack([ranges[ok] * np.cos(a), ranges[ok] * np.sin(a)]))
        poses.append(pose)
    return scans, poses


def write_layer_files(folder: Path, scans: list[np.ndarray]) -> tuple[list[Path], Path]:
    """The layers as YDLIDAR CSV files (layer00.csv, ...) and the nest wall map (walls.csv), as
    `slam layers` reads them."""
    files = []
    for k, scan in enumerate(scans):
        files.append(folder / f"layer{k:02d}.csv")
        write_laser_csv(files[-1], scan)
    walls = folder / "walls.csv"
    walls.write_text("x1,y1,x2,y2\n" + "".join(",".join(map(str, w)) + "\n" for w in NEST_WALLS))
    return files, walls
