from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from slam.sim.config import SimConfig
from slam.sim.drives import build_path, corridor_y
from slam.sim.scene import Scene
from slam.sim.trajectory import Trajectory


def test_tables_match_a_real_park() -> None:
    scene = Scene(SimConfig())
    row = scene.rows[1]
    table = np.array([0])
    low = scene.panel_z(row, table, np.array([row.y_low]))[0] - row.table_base[0]
    high = scene.panel_z(row, table, np.array([row.y_high]))[0] - row.table_base[0]
    assert low == pytest.approx(0.8) and 1.6 < high < 1.75
    assert 1.7 < row.y_high - row.y_low < 1.9  # a 2 m panel tilted 25 degrees
    assert np.diff(row.pole_x).max() <= 4.0 + 1.0 and len(row.table_x0) >= 10
    assert scene.rows[2].y - scene.rows[1].y == 4.5


def test_ground_is_not_one_plane() -> None:
    """A plane fitted to the ground near the sensor is wrong by several cm a few metres away."""
    scene = Scene(SimConfig())
    rng = np.random.default_rng(0)
    near = rng.uniform(-3, 3, (500, 2)) + [20, 10]
    A = np.c_[near, np.ones(len(near))]
    coef, *_ = np.linalg.lstsq(A, scene.height(near), rcond=None)
    far = rng.uniform(-3, 3, (500, 2)) + [32, 10]
    error = np.abs(np.c_[far, np.ones(len(far))] @ coef - scene.height(far))
    assert error.max() > 0.05


def test_gradient_matches_height() -> None:
    scene = Scene(SimConfig())
    xy = np.array([[10.03, 3.07], [55.04, 12.01]])  # inside roughness cells (0.1 m), not on edges
    h = 1e-5
    numeric = np.stack(
        [
            (scene.height(xy + [h, 0]) - scene.height(xy - [h, 0])) / (2 * h),
            (scene.height(xy + [0, h]) - scene.height(xy - [0, h])) / (2 * h),
        ],
        axis=-1,
    )
    np.testing.assert_allclose(scene.gradient(xy), numeric, atol=1e-6)


def test_vegetation_is_denser_in_corridors_than_under_panels() -> None:
    scene = Scene(SimConfig.model_validate({"vegetation": {"level": "high"}}))
    row = scene.rows[2]
    under = np.c_[np.linspace(5, 60, 200), np.full(200, row.y)]
    corridor = np.c_[np.linspace(5, 60, 200), np.full(200, row.y + 2.25)]
    assert scene.density(corridor).mean() > 1.5 * scene.density(under).mean()
    assert scene.canopy(corridor, 0.0).max() == pytest.approx(1.2, abs=0.1)
    assert scene.canopy(under, 0.0).mean() < scene.canopy(corridor, 0.0).mean()


def test_row_drive_is_about_130_m_down_one_corridor() -> None:
    config = SimConfig()
    scene = Scene(config)
    traj = Trajectory(config, scene)
    t = np.arange(0, traj.duration, 0.1)
    p = traj.position(t)
    length = traj.distance(traj.duration) - traj.distance(0)
    assert 130 <= length <= 160
    assert np.abs(p[:, 1] - corridor_y(config, config.drive.corridor)).max() < 0.2
    assert (
        np.linalg.norm(p[t < config.drive.standstill - 0.1, :2] - p[0, :2], axis=1).max() < 1e-3
    )  # standstill
    speed = np.linalg.norm(traj.velocity(t)[:, :2], axis=1)
    assert speed.max() == pytest.approx(0.9, abs=0.05)
    roll_pitch = traj.rotation(t).as_euler("ZYX")[:, 1:]
    assert np.abs(roll_pitch).max() > np.deg2rad(0.5)  # follows the terrain


def test_serpentine_joins_corridors_and_returns_past_the_start() -> None:
    config = SimConfig.model_validate({"drive": {"scenario": "serpentine", "corridors": 2}})
    path = build_path(config)
    s = np.linspace(0, path.length, 4000)
    xy, heading, _ = path.at(s)
    start = xy[0]
    first = corridor_y(config, 2)
    second = corridor_y(config, 3)
    assert np.any(np.abs(xy[:, 1] - second) < 0.01)  # drives the next corridor
    late = s > path.length * 0.8
    assert np.linalg.norm(xy[late] - start, axis=1).min() < 0.5  # passes the start again
    assert np.abs(xy[late, 1] - first).min() < 0.01
    assert np.abs(np.diff(np.unwrap(heading))).max() < 0.05  # no kinks


def test_config_is_validated() -> None:
    with pytest.raises(ValidationError, match="corridor"):
        SimConfig.model_validate({"drive": {"corridor": 9}})
    with pytest.raises(ValidationError, match="needs drive.corridors"):
        SimConfig.model_validate({"drive": {"scenario": "serpentine", "corridors": 4}})
    with pytest.raises(ValidationError, match="extra"):
        SimConfig.model_validate({"park": {"rowz": 3}})
