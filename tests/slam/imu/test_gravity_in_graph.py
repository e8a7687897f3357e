"""Gravity factors against the simulator: the accelerometer holds the tilt the odometry drifts
in, with its bias estimated, and the factor's Jacobians are those of its error."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import A, X

from slam.config import SlamConfig
from slam.graph.solve import FrontEnd, solve
from slam.imu.gravity_in_graph import _Pair, tilt_error, tilt_factor, tilt_jacobians
from tests.slam.imu.simulated_drive import EPOCH, SECONDS, Drive

PITCH_DRIFT = 1e-5  # rad per 0.1 s step: 5 mrad over the drive, as a swaying row's odometry


def drifting_front(drive: Drive) -> tuple[FrontEnd, np.ndarray]:
    """The drive's odometry with its pitch drifting and a few millimetres of jitter, and the
    true poses."""
    stamps = EPOCH + np.arange(0.5, SECONDS - 0.5, 0.1)
    truth = np.stack([drive.pose(t) for t in stamps])
    rng = np.random.default_rng(11)
    drift = gtsam.Pose3.Expmap(np.array([0.0, PITCH_DRIFT, 0.0, 0.0, 0.0, 0.0]))
    odometry = [gtsam.Pose3()]
    for k in range(1, len(stamps)):
        step = gtsam.Pose3(truth[k - 1]).between(gtsam.Pose3(truth[k])).compose(drift)
        odometry.append(odometry[-1].compose(step))
    jittered = [
        (p * gtsam.Pose3.Expmap(np.r_[rng.normal(0, 1e-4, 3), rng.normal(0, 2e-3, 3)])).matrix()
        for p in odometry
    ]
    jittered[0] = np.eye(4)
    down = truth[0][:3, :3].T @ [0.0, 0.0, -1.0]  # the first scan levelled exactly
    front = FrontEnd(stamps, np.stack(jittered), [None] * len(stamps), [], [], down, drive.track)
    return front, truth


def climb(poses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Height gained since the start, beyond the truth's (m)."""
    return (poses[:, 2, 3] - poses[0, 2, 3]) - (truth[:, 2, 3] - truth[0, 2, 3])


@pytest.mark.parametrize("factors", [True, False])
def test_gravity_holds_the_tilt_the_odometry_drifts_in(drive: Drive, factors: bool) -> None:
    front, truth = drifting_front(drive)
    config = SlamConfig.model_validate(
        {
            "imu": {
                "translation": list(drive.config.imu.offset),
                "advanced": {"gravity_factors": factors},
            },
            "loops": {"enabled": False},
            "gnss": {"enabled": False},
        }
    )
    result = solve(front, config)
    worst = float(np.abs(climb(result.poses, truth)).max())
    if factors:
        assert result.gravity is not None and len(result.gravity.pairs) >= SECONDS - 4
        assert worst < 0.02
        bias = np.asarray(result.gravity.summary(result.solution)["final_bias"])
        assert np.all(np.isfinite(bias)) and np.linalg.norm(bias) < 0.2
    else:
        assert result.gravity is None
        assert worst > 0.05  # the drift the factors take out


def test_the_tilt_jacobians_are_its_errors_derivatives() -> None:
    rng = np.random.default_rng(2)
    weight, measured = 9.8, rng.normal(0, 1, 3) + [0, 0, 9.8]
    turn = np.eye(3) + rng.normal(0, 0.05, (3, 3))
    pose = gtsam.Pose3.Expmap(rng.normal(0, 0.3, 6))
    bias = rng.normal(0, 0.1, 3)

    def error_at(pose: gtsam.Pose3, bias: np.ndarray) -> np.ndarray:
        return tilt_error(weight, measured, turn, pose.rotation().matrix(), bias)

    error = error_at(pose, bias)
    up = pose.rotation().matrix().T @ [0.0, 0.0, 1.0]
    np.testing.assert_allclose(error, weight * up - measured - turn @ bias)
    turned = gtsam.Pose3(gtsam.Rot3.Yaw(0.3), gtsam.Point3(1.0, 2.0, 0.0)).compose(pose)
    np.testing.assert_allclose(error_at(turned, bias), error, atol=1e-12)
    jx, ja = tilt_jacobians(weight, turn, pose.rotation().matrix())
    eps = 1e-6
    for i in range(6):
        numeric = (error_at(pose.retract(eps * np.eye(6)[i]), bias) - error) / eps
        np.testing.assert_allclose(jx[:, i], numeric, atol=1e-4)
    for i in range(3):
        numeric = (error_at(pose, bias + eps * np.eye(3)[i]) - error) / eps
        np.testing.assert_allclose(ja[:, i], numeric, atol=1e-4)


def test_the_linear_tilt_factor_costs_what_the_exact_error_does() -> None:
    """Exact for a turn about the vertical and any bias, within the square of a tilt change of
    milliradians."""
    rng = np.random.default_rng(3)
    start = gtsam.Pose3.Expmap(np.r_[rng.normal(0, 0.05, 2), 1.0, rng.normal(0, 1, 3)])
    weight, turn, sigma = 9.8, np.eye(3) + rng.normal(0, 0.05, (3, 3)), 0.01
    measured = weight * start.rotation().matrix()[2] + rng.normal(0, sigma, 3)
    factor = tilt_factor(_Pair(3, weight, measured, turn), start.matrix(), sigma)

    def cost(pose: gtsam.Pose3, bias: np.ndarray) -> tuple[float, float]:
        values = gtsam.Values()
        values.insert(X(3), pose)
        values.insert(A(3), gtsam.Point3(*bias))
        exact = tilt_error(weight, measured, turn, pose.rotation().matrix(), bias)
        return factor.error(values), 0.5 * float(exact @ exact) / sigma**2

    bias = rng.normal(0, 0.05, 3)
    yawed = gtsam.Pose3(gtsam.Rot3.Yaw(0.7), gtsam.Point3(3.0, -1.0, 0.2)).compose(start)
    linear, exact = cost(yawed, bias)
    assert linear == pytest.approx(exact, rel=1e-9)
    tilted = start.retract(np.r_[0.002, -0.001, 0.0, 0.0, 0.0, 0.0])
    linear, exact = cost(tilted, bias)
    assert linear == pytest.approx(exact, rel=1e-3)
