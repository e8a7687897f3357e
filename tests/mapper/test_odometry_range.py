"""The odometry registers only returns between min_range (the mower itself) and max_range, and
each kept point keeps its own intensity."""

from __future__ import annotations

import numpy as np

from slam.config.odometry import OdometryConfig
from slam.io.records import Scan
from slam.odometry import Odometry


def test_registered_points_are_those_in_range_with_their_intensity() -> None:
    rng = np.random.default_rng(5)
    direction = rng.normal(size=(3000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    ranges = rng.uniform(0.0, 120.0, 3000)
    ranges[:4] = [1.5001, 79.9999, 1.4999, 80.0001]  # just inside and just outside
    points = direction * ranges[:, None]
    scan = Scan(0.0, points, intensity=ranges.astype(np.float32))
    config = OdometryConfig(min_range=1.5, max_range=80.0, refine=False)

    step = Odometry(config).register(scan)

    inside = (ranges >= 1.5) & (ranges <= 80.0)
    assert inside[:4].tolist() == [True, True, False, False]
    assert np.allclose(step.points, points[inside])
    assert np.allclose(step.intensity, np.linalg.norm(step.points, axis=1), atol=1e-4)
