"""The odometry registers only returns between min_range (the mower itself) and max_range, and
each kept point keeps its own intensity; a scan with none in range carries the motion on by one
step, and the scan after it is matched over one step, not over both."""

from __future__ import annotations

import numpy as np
import pytest

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.io.records import Scan
from slam.odometry.gaussian_map import Alignment
from slam.odometry.registration import Odometry
from tests.slam.odometry.test_gaussian_map import box_scene


def test_registered_points_are_those_in_range_with_their_intensity() -> None:
    rng = np.random.default_rng(5)
    direction = rng.normal(size=(3000, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    ranges = rng.uniform(0.0, 120.0, 3000)
    ranges[:4] = [1.5001, 79.9999, 1.4999, 80.0001]  # just inside and just outside
    points = direction * ranges[:, None]
    scan = Scan(0.0, points, intensity=ranges.astype(np.float32))
    config = OdometryConfig(min_range=1.5, max_range=80.0, advanced=OdometryAdvanced(refine=False))

    step = Odometry(config).register(scan)

    inside = (ranges >= 1.5) & (ranges <= 80.0)
    assert inside[:4].tolist() == [True, True, False, False]
    assert np.allclose(step.points, points[inside])
    assert np.allclose(step.intensity, np.linalg.norm(step.points, axis=1), atol=1e-4)


@pytest.mark.parametrize("empty", [[4], [3, 4]])
def test_after_scans_with_nothing_in_range_the_motion_is_counted_once(empty: list[int]) -> None:
    """Driving 0.1 m a scan: the refinement of the scan after the empty ones starts where the
    vehicle is (KISS-ICP's reference was carried on with the pose), not one step ahead per
    empty scan (two steps ahead went to the jump guard, which then replaced good steps).
    KISS-ICP's voxels are made fine, so that its step is good to a millimetre here."""
    world = box_scene()
    odometry = Odometry(OdometryConfig(advanced=OdometryAdvanced(voxel_size=0.5)))
    starts = []
    align = odometry.gaussians.align

    def spied(sample: np.ndarray, pose: np.ndarray, *args: object) -> Alignment:
        starts.append(pose[:3, 3].copy())
        return align(sample, pose, *args)

    odometry.gaussians.align = spied
    after = empty[-1] + 1
    for i in range(after + 1):
        beyond = np.full((200, 3), 500.0)  # nothing within max_range
        step = odometry.register(Scan(0.1 * i, beyond if i in empty else world - [0.1 * i, 0, 0]))
    np.testing.assert_allclose(starts[-1], [0.1 * after, 0.0, 0.0], atol=0.005)
    np.testing.assert_allclose(step.pose[:3, 3], [0.1 * after, 0.0, 0.0], atol=0.005)
    assert odometry.jumps == 0
