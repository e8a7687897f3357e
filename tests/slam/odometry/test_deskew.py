"""Deskewing on the true time scale: equal to KISS-ICP's on a full sweep, and still exact on the
sector a pre-filter leaves, where KISS-ICP's rescaled times distort the scan by centimetres."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from kiss_icp.preprocess import Preprocessor
from scipy.spatial.transform import Rotation

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.io.records import Scan
from slam.odometry.deskew import ROTATION_STEP, _left_jacobian, deskew, deskew_turned
from slam.odometry.registration import Odometry

STEP = 0.1  # s between poses
TWIST = np.array([0.02, -0.01, 0.3, 0.9, 0.05, -0.02])  # per step: rotation, then translation


def measured(world: np.ndarray, times: np.ndarray, reference: float) -> np.ndarray:
    """World points (the sensor frame at `reference`) as a sensor moving with TWIST per STEP
    sees them, each at its own time."""
    out = np.empty_like(world)
    for k, (point, t) in enumerate(zip(world, times, strict=True)):
        pose = gtsam.Pose3.Expmap(TWIST * (t - reference) / STEP)
        out[k] = pose.transformTo(point)
    return out


@pytest.fixture()
def world() -> np.ndarray:
    rng = np.random.default_rng(3)
    directions = rng.normal(size=(4000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return directions * rng.uniform(3.0, 60.0, (4000, 1))


def motion() -> np.ndarray:
    return gtsam.Pose3.Expmap(TWIST).matrix()


def test_a_full_sweep_is_deskewed_as_kiss_icp_does(world: np.ndarray) -> None:
    times = np.linspace(0.0, STEP, len(world))
    points = measured(world, times, STEP)
    ours = deskew(points, times, STEP, STEP, motion())
    theirs = Preprocessor(1000.0, 0.0, True, 1).preprocess(points, times, motion())
    np.testing.assert_allclose(ours, theirs, atol=1e-9)
    np.testing.assert_allclose(ours, world, atol=1e-9)


def test_a_sector_is_deskewed_on_its_own_times(world: np.ndarray) -> None:
    times = np.linspace(0.06, STEP, len(world))  # 40 ms of the sweep left by a filter
    points = measured(world, times, STEP)
    np.testing.assert_allclose(deskew(points, times, STEP, STEP, motion()), world, atol=1e-9)
    rescaled = Preprocessor(1000.0, 0.0, True, 1).preprocess(points, times, motion())
    assert np.linalg.norm(rescaled - world, axis=1).max() > 0.3  # the whole step over 40 ms


def test_the_odometry_deskews_a_sector_with_the_predicted_motion(world: np.ndarray) -> None:
    """The second scan keeps only its last 40 ms; with the motion predicted over the 0.1 s since
    the first pose, its registered points are the world as seen at its pose's instant."""
    odometry = Odometry(
        OdometryConfig(min_range=0.0, max_range=100.0, advanced=OdometryAdvanced(refine=False))
    )
    full = np.linspace(0.0, STEP, len(world))
    odometry.register(Scan(0.0, measured(world, full, STEP), time=full))
    sector = np.linspace(0.06, STEP, len(world))
    scan = Scan(STEP, measured(world, sector, STEP), time=sector)  # sweep from 0.1 s
    step = odometry.register(scan, prediction=motion())
    assert step.stamp == pytest.approx(2 * STEP)
    np.testing.assert_allclose(step.points, world, atol=1e-6)


def test_the_duration_must_be_positive(world: np.ndarray) -> None:
    with pytest.raises(ValueError, match="duration"):
        deskew(world, np.zeros(len(world)), 0.0, 0.0, np.eye(4))


def test_measured_rotations_turn_each_point_by_its_instant() -> None:
    """deskew_turned against a plain numpy reference: each point's time rounded to the rotation
    step, turned by that step's rotation, moved by its share of the twist's translation."""
    rng = np.random.default_rng(7)
    points = rng.uniform(-40, 40, (5000, 3))
    times = rng.uniform(-STEP, 0.0, len(points))  # unsorted, as a filter may leave them
    times[:4] = [0.0, -0.5 * ROTATION_STEP, -1.5 * ROTATION_STEP, -2.5 * ROTATION_STEP]  # ties
    reference = 0.0
    asked: list[np.ndarray] = []

    def turning(instants: np.ndarray) -> np.ndarray:
        asked.append(instants)
        return Rotation.from_rotvec(np.outer(instants - reference, [0.3, -0.2, 1.1])).as_matrix()

    ours = deskew_turned(points, times, reference, STEP, motion(), turning)
    offset = times - reference
    steps, which = np.unique(np.round(offset / ROTATION_STEP).astype(np.int64), return_inverse=True)
    np.testing.assert_array_equal(asked[0], reference + steps * ROTATION_STEP)
    u = np.linalg.solve(_left_jacobian(np.asarray(TWIST[:3])), motion()[:3, 3])
    expected = np.einsum("nij,nj->ni", turning(asked[0])[which], points)
    np.testing.assert_allclose(ours, expected + (offset / STEP)[:, None] * u, rtol=0, atol=1e-12)
