"""A KISS-ICP step far from the prediction (a slip on a thin cloud) is replaced by the
prediction; an ordinary correction is kept; on the first step only the rotation is predicted."""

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


def second_step(
    kiss_step: np.ndarray, config: OdometryConfig, rotation_only: bool = False
) -> tuple[np.ndarray, Odometry]:
    """The second scan's pose when KISS-ICP reports `kiss_step` against the prediction MOTION."""
    points = np.random.default_rng(0).uniform(-20.0, 20.0, (500, 3))
    odometry = Odometry(config)
    odometry.register(Scan(0.0, points))

    def registered(frame: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        odometry.icp.last_pose = odometry.icp.last_pose @ kiss_step
        return frame, frame

    odometry.icp.register_frame = registered
    return odometry.register(Scan(0.1, points), MOTION, rotation_only).pose, odometry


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


def test_the_first_step_leaves_the_translation_to_the_scan() -> None:
    """Before any velocity is known only the gyro's rotation is predicted: a step that moved
    2 m is the scan's to say (kept, and the refinement's prior holds only the rotation), a
    0.3 rad turn the gyro did not see is still a jump."""
    config = OdometryConfig(refine=False)
    pose, odometry = second_step(MOTION @ offset(2.0), config, rotation_only=True)
    np.testing.assert_allclose(pose, MOTION @ offset(2.0), atol=1e-12)
    assert odometry.jumps == 0
    pose, odometry = second_step(MOTION @ offset(0.0, yaw=0.3), config, rotation_only=True)
    np.testing.assert_allclose(pose, MOTION, atol=1e-12)
    assert odometry.jumps == 1
    prior = odometry._motion_prior(np.eye(4), MOTION, rotation_only=True)
    assert prior is not None and prior.sigma_translation == np.inf
    assert prior.sigma_rotation == config.motion_prior_rotation
