"""The simulator's layout truth matches the scene it simulated: its poles stand where the bag's
pole returns are, its tables where the panel returns are, on flat ground and on a hillside."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slam.io import open_source
from slam.layout.geojson import read_layout
from slam.sim.config import sim_config
from slam.sim.layout_truth import TERRAIN_TRUTH_FILE, scene_layout
from slam.sim.scene import PANEL, POLE, Scene
from slam.sim.simulation import simulate


@pytest.fixture(scope="module")
def standstill(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 s standing at the start (the drive's standstill): every scan has the first pose."""
    out = tmp_path_factory.mktemp("truth")
    simulate(sim_config(None, {"drive.seconds": 3.0, "lidar.columns": 512}), out)
    return out


def _world_points(out: Path) -> tuple[np.ndarray, np.ndarray]:
    """All scans' returns in the world by the reference's first pose, and their classes."""
    from scipy.spatial.transform import Rotation

    ref = np.loadtxt(out / "reference_tum.txt")[0]
    rotation, position = Rotation.from_quat(ref[4:8]), ref[1:4]
    labels = np.load(out / "labels.npz")["labels"]
    points, classes = [], []
    with open_source([out / "run.bag"]) as source:
        for k, scan in enumerate(source.records(["scan"])):
            points.append(rotation.apply(scan.points) + position)
            classes.append(labels[k][scan.source_index])
    return np.vstack(points), np.concatenate(classes)


def test_poles_and_tables_stand_where_the_returns_are(standstill: Path) -> None:
    truth, frame = read_layout(standstill / "layout_truth.geojson")
    assert frame.georeferenced
    points, classes = _world_points(standstill)
    pole_points = points[classes == POLE]
    feet = np.array([p.foot for p in truth.poles])
    nearest = np.linalg.norm(pole_points[:, None, :2] - feet[None, :, :2], axis=2)
    k = nearest.argmin(axis=1)
    off_axis = nearest.min(axis=1)  # a 2.5 cm pole, 2 cm of range noise
    assert np.median(off_axis) < 0.035 and np.percentile(off_axis, 99) < 0.1
    tops = feet[k, 2] + np.array([truth.poles[i].height for i in k])
    assert np.all(pole_points[:, 2] >= feet[k, 2] - 0.05) and np.all(
        pole_points[:, 2] <= tops + 0.05
    )
    panel_points = points[classes == PANEL]
    on_a_table = np.zeros(len(panel_points), bool)
    for t in truth.tables:
        c = t.corners
        normal = np.cross(c[1] - c[0], c[3] - c[0])
        normal /= np.linalg.norm(normal)
        rel = panel_points - c[0]
        s = rel @ (c[1] - c[0]) / np.sum((c[1] - c[0]) ** 2)
        r = rel @ (c[3] - c[0]) / np.sum((c[3] - c[0]) ** 2)
        inside = (s > -0.01) & (s < 1.01) & (r > -0.01) & (r < 1.01)
        on_a_table |= inside & (np.abs(rel @ normal) < 0.08)
    assert on_a_table.mean() > 0.99


def test_terrain_truth_is_the_scene_s_ground_and_canopy(standstill: Path) -> None:
    meta = json.loads((standstill / "meta.json").read_text())
    assert "layout_truth" not in meta  # meta.json stays as it was
    scene = Scene(sim_config(None, {"drive.seconds": 3.0, "lidar.columns": 512}))
    with np.load(standstill / TERRAIN_TRUTH_FILE) as f:
        x0, y0, cell, dtm, veg = (f[k] for k in ("x0", "y0", "cell", "dtm", "vegetation_height"))
    i, j = 37, 211
    xy = np.array([x0 + (j + 0.5) * cell, y0 + (i + 0.5) * cell])
    assert dtm[i, j] == pytest.approx(float(scene.height(xy)), abs=1e-5)
    assert veg[i, j] == pytest.approx(float(scene.calm_canopy(xy)), abs=1e-5)
    assert veg.max() > 0.05  # the default park has low vegetation


def test_on_a_hillside_tables_and_poles_stand_on_the_slope() -> None:
    config = sim_config(None, {"ground.terrain": "hillside", "park.row_length": 26.0})
    scene = Scene(config)
    layout = scene_layout(scene)
    for pole in layout.poles:
        assert pole.foot[2] == pytest.approx(float(scene.height(pole.foot[:2])), abs=1e-9)
        assert 0.7 < pole.height < 1.8
    for table in layout.tables:
        assert 0.6 < table.low_edge_height < 1.0  # the base line follows the slope
        assert table.tilt_deg > config.park.tilt_deg  # the 6% grade along the row adds to it
        assert 180.0 < table.azimuth_deg < 195.0  # facing south, turned by the grade
    ground_z = [t.corners[0, 2] - t.low_edge_height for t in layout.tables]
    assert np.ptp(ground_z) > 1.0  # 26 m at 6% and 6 rows at 4%
