"""A KISS-ICP step far from the prediction (a slip on a thin cloud) is replaced by the
prediction; an ordinary correction is kept."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from slam.config.odometry import OdometryConfig
from slam.io.records import Scan
from slam.odometry import JUMP_SIGMAS, Odometry

MOTION = gtsam.Pose3.Expmap(np.array([0.0, 0.0, 0.02, 0.09, 0.0, 0.0])).matrix()


def offset(x: float, yaw: float = 0.0) -> np.ndarray:
    return gtsam.Pose3.Expmap(np.array([0.0, 0.0, yaw, x, 0.0, 0.0])).matrix()


def second_step(kiss_step: np.ndarray, config: OdometryConfig) -> tuple[np.ndarray, Odometry]:
    """The second scan's pose when KISS-ICP reports `kiss_step` against the prediction MOTION."""
    points = np.random.default_rng(0).uniform(-20.0, 20.0, (500, 3))
    odometry = Odometry(config)
    odometry.register(Scan(0.0, points))

    def registered(frame: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        odometry.icp.last_pose = odometry.icp.last_pose @ kiss_step
        return frame, frame

    odometry.icp.register_frame = registered
    return odometry.register(Scan(0.1, points), prediction=MOTION).pose, odometry


@pytest.mark.parametrize("off", [offset(2.0), offset(0.0, yaw=0.3), offset(-0.5)])
def test_a_jump_is_replaced_by_the_prediction(off: np.ndarray) -> None:
    pose, odometry = second_step(MOTION @ off, OdometryConfig(refine=False))
    np.testing.assert_allclose(pose, MOTION, atol=1e-12)
    assert odometry.jumps == 1
    np.testing.assert_allclose(odometry.icp.last_pose, MOTION, atol=1e-12)  # KISS-ICP follows


def test_a_correction_within_the_bound_is_kept() -> None:
    config = OdometryConfig(refine=False)
    small = offset(0.5 * JUMP_SIGMAS * config.motion_prior_translation)
    pose, odometry = second_step(MOTION @ small, config)
    np.testing.assert_allclose(pose, MOTION @ small, atol=1e-12)
    assert odometry.jumps == 0


def test_without_a_motion_prior_nothing_is_replaced() -> None:
    config = OdometryConfig(refine=False, motion_prior_translation=None)
    pose, odometry = second_step(MOTION @ offset(2.0), config)
    np.testing.assert_allclose(pose, MOTION @ offset(2.0), atol=1e-12)
    assert odometry.jumps == 0
