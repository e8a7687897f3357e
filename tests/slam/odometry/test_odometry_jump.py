"""A KISS-ICP step far from the prediction (a slip on a thin cloud) is replaced by the
prediction, and KISS-ICP's map and threshold take the scan in as if it had found the prediction;
an ordinary correction is kept; on the first step only the rotation is predicted."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.io.records import Scan
from slam.odometry.coarse_icp import CoarseMatch
from slam.odometry.registration import Odometry
from tests.slam.odometry.test_gaussian_map import box_scene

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

    match = odometry.coarse.match

    def matched(points: np.ndarray, motion: np.ndarray) -> CoarseMatch:
        out = match(points, motion)
        out.pose = odometry.coarse.pose @ kiss_step
        return out

    odometry.coarse.match = matched
    return odometry.register(Scan(0.1, points), MOTION, rotation_only).pose, odometry


@pytest.mark.parametrize("off", [offset(2.0), offset(0.0, yaw=0.3), offset(-0.5)])
def test_a_jump_is_replaced_by_the_prediction(off: np.ndarray) -> None:
    pose, odometry = second_step(
        MOTION @ off, OdometryConfig(advanced=OdometryAdvanced(refine=False))
    )
    np.testing.assert_allclose(pose, MOTION, atol=1e-12)
    assert odometry.jumps == 1
    np.testing.assert_allclose(odometry.coarse.pose, MOTION, atol=1e-12)  # KISS-ICP follows


def test_a_correction_within_the_bound_is_kept() -> None:
    config = OdometryConfig(advanced=OdometryAdvanced(refine=False))
    small = offset(0.5 * config.advanced.jump_sigmas * config.advanced.motion_prior_translation)
    pose, odometry = second_step(MOTION @ small, config)
    np.testing.assert_allclose(pose, MOTION @ small, atol=1e-12)
    assert odometry.jumps == 0


def test_without_a_motion_prior_nothing_is_replaced() -> None:
    config = OdometryConfig(advanced=OdometryAdvanced(refine=False, motion_prior_translation=None))
    pose, odometry = second_step(MOTION @ offset(2.0), config)
    np.testing.assert_allclose(pose, MOTION @ offset(2.0), atol=1e-12)
    assert odometry.jumps == 0


def test_the_first_step_leaves_the_translation_to_the_scan() -> None:
    """Before any velocity is known only the gyro's rotation is predicted: a step that moved
    2 m is the scan's to say (kept, and the refinement's prior holds only the rotation), a
    0.3 rad turn the gyro did not see is still a jump."""
    config = OdometryConfig(advanced=OdometryAdvanced(refine=False))
    pose, odometry = second_step(MOTION @ offset(2.0), config, rotation_only=True)
    np.testing.assert_allclose(pose, MOTION @ offset(2.0), atol=1e-12)
    assert odometry.jumps == 0
    pose, odometry = second_step(MOTION @ offset(0.0, yaw=0.3), config, rotation_only=True)
    np.testing.assert_allclose(pose, MOTION, atol=1e-12)
    assert odometry.jumps == 1
    prior = odometry._motion_prior(np.eye(4), MOTION, rotation_only=True)
    assert prior is not None and prior.sigma_translation == np.inf
    assert prior.sigma_rotation == config.advanced.motion_prior_rotation


def test_a_replaced_step_leaves_kiss_icp_as_it_would_have_found_the_prediction() -> None:
    """The real KISS-ICP, driving 0.1 m a scan; the fifth scan is seen from 0.5 m further on than
    predicted, so its step is replaced. KISS-ICP's local map, threshold and motion must then be
    those of a run whose matching found the predicted pose, and so must the next scan's pose: the
    slipped copy of the scan is not left in the map that registers the next scans."""
    world = box_scene()
    slip = 4
    scans = [world - [0.1 * i + (0.5 if i == slip else 0.0), 0.0, 0.0] for i in range(slip + 2)]
    jumped, found = (
        Odometry(OdometryConfig(advanced=OdometryAdvanced(refine=False))),
        Odometry(OdometryConfig(advanced=OdometryAdvanced(refine=False))),
    )
    registration = found.coarse.kiss.registration
    align = registration.align_points_to_map
    for i, points in enumerate(scans):
        if i == slip:  # this run's matching finds the prediction (its initial guess) instead
            registration.align_points_to_map = lambda **kw: kw["initial_guess"]
        elif i == slip + 1:
            registration.align_points_to_map = align
        prediction = offset(0.1) if i else None
        poses = [o.register(Scan(0.1 * i, points), prediction).pose for o in (jumped, found)]
        if i == slip:
            assert (jumped.jumps, found.jumps) == (1, 0)
            a, b = jumped.coarse.kiss, found.coarse.kiss
            cloud_a, cloud_b = (np.sort(k.local_map.point_cloud(), axis=0) for k in (a, b))
            np.testing.assert_allclose(cloud_a, cloud_b, atol=1e-9)
            assert a.adaptive_threshold.get_threshold() == pytest.approx(
                b.adaptive_threshold.get_threshold(), abs=1e-12
            )
            np.testing.assert_allclose(a.last_delta, b.last_delta, atol=1e-12)
        np.testing.assert_allclose(poses[0], poses[1], atol=1e-9)
    np.testing.assert_allclose(poses[0][:3, 3], [0.1 * (slip + 1), 0.0, 0.0], atol=0.02)
