from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.export.synthetic import SyntheticMap, synthetic_park
from slam.outputs.map_json import write_map_json
from slam.outputs.ply import write_map_ply

ORIGIN = (52.5, 13.4, 40.0)  # lat, lon, alt: UTM zone 33N
START = 1.7e9  # Unix seconds


@pytest.fixture(scope="session")
def park() -> SyntheticMap:
    return synthetic_park()


def write_run(folder: Path, park: SyntheticMap, origin: tuple | None) -> Path:
    """A `slam run` folder holding only the map of `park`."""
    folder.mkdir(parents=True, exist_ok=True)
    stamps = START + np.arange(len(park.points)) * 1e-3
    write_map_ply(folder / "map.ply", park.points, park.intensity, stamps)
    write_map_json(
        folder / "map.json",
        frame="enu" if origin else "odom",
        origin=origin,
        voxel_size=0.1,
        points=park.points,
    )
    return folder


@pytest.fixture(scope="session")
def park_run(park: SyntheticMap, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_run(tmp_path_factory.mktemp("park_run"), park, ORIGIN)
