from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.sim.planar.floor_plan import FloorPlan, PlanarScanner
from slam.sim.planar.laser_bag import simulate_laser_bag
from slam.sim.planar.scenes import office, office_drive


@pytest.fixture(scope="session")
def office_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, FloorPlan, dict]:
    """A robot driving through two rooms for about 15 s."""
    path = tmp_path_factory.mktemp("map2d") / "office.bag"
    plan = office()
    scanner = PlanarScanner(increment=np.deg2rad(1.0), noise=0.01, range_max=10)
    track, made = simulate_laser_bag(path, plan, office_drive(), scanner, seed=3)
    return path, plan, {"track": track, "made": made, "scanner": scanner}
