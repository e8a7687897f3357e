from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.planar.sim2d import FloorPlan, PlanarScanner, box
from slam.planar.sim_bag import LaserDrive, simulate_laser_bag

ROOM_W, ROOM_H = 5.76, 4.95  # the YDLIDAR study's room
WINDOW = (1.5, 2.7)  # along the top wall: glass, no returns


def room_plan() -> FloorPlan:
    """The study's room with a window (no returns) in its top wall, a cabinet and a bin."""
    w, h = ROOM_W, ROOM_H
    walls = [[0, 0, w, 0], [w, 0, w, h], [w, h, WINDOW[1], h], [WINDOW[0], h, 0, h], [0, h, 0, 0]]
    cabinet = box(4.5, 0.3, 5.4, 1.0)
    return FloorPlan(np.vstack([walls, cabinet]), [[1.0, 1.0, 0.25]])


def office_plan() -> FloorPlan:
    walls = list(box(0, 0, 8, 5)) + [[4, 0, 4, 2], [4, 3, 4, 5]]
    return FloorPlan(np.array(walls), [[6.5, 1.5, 0.3]])


@pytest.fixture(scope="session")
def office_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, FloorPlan, dict]:
    """A robot driving through two rooms for about 20 s, spinning a little as it goes."""
    path = tmp_path_factory.mktemp("map2d") / "office.bag"
    plan = office_plan()
    drive = LaserDrive(
        np.array([[1, 1], [3, 1], [3, 2.5], [6, 2.5], [6, 4]]), speed=0.8, spin_rate=0.0
    )
    scanner = PlanarScanner(increment=np.deg2rad(1.0), noise=0.01, range_max=10)
    track, made = simulate_laser_bag(path, plan, drive, scanner, seed=3)
    return path, plan, {"track": track, "made": made, "scanner": scanner}
