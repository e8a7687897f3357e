"""The IMU's motion prediction for registration: in a turn it follows the rotation that a
constant-velocity guess misses; where the IMU is silent it gives way."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.imu_prediction import ImuMotionPrediction
from tests.mapper.test_imu_factors import EPOCH, Drive, drive  # noqa: F401 (fixture)

DT = 0.1


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(a[:3, :3].T @ b[:3, :3]).magnitude()))


def _config(drive: Drive) -> SlamConfig:  # noqa: F811
    config = SlamConfig()
    config.imu.translation = tuple(drive.config.imu.offset)
    return config


@pytest.mark.parametrize("start", [36.0047, 38.0047, 44.0041])
def test_prediction_follows_the_motion_better_than_constant_velocity(
    drive: Drive,  # noqa: F811
    start: float,
) -> None:
    t0 = EPOCH + start
    last = np.linalg.inv(drive.pose(t0 - DT)) @ drive.pose(t0)
    truth = np.linalg.inv(drive.pose(t0)) @ drive.pose(t0 + DT)
    prediction = ImuMotionPrediction(drive.track, _config(drive))
    first = prediction.predict(t0, t0 + DT, last, DT)
    for k in range(300, 0, -1):  # 30 s of registered steps before: the bias is learnt
        a = t0 - k * DT
        registered = np.linalg.inv(drive.pose(a)) @ drive.pose(a + DT)
        prediction.update(a, a + DT, registered)
    predicted = prediction.predict(t0, t0 + DT, last, DT)
    assert predicted is not None
    error = _angle_deg(predicted, truth)
    assert error < 0.01  # the gyro's noise over 0.1 s
    assert error < 0.5 * _angle_deg(first, truth)  # before learning its bias, the gyro is off
    if _angle_deg(last, truth) > 0.05:  # where the turn rate changes
        assert error < 0.5 * _angle_deg(last, truth)
    assert np.linalg.norm(predicted[:3, 3] - truth[:3, 3]) < 0.01


def test_no_prediction_where_the_imu_is_silent(drive: Drive) -> None:  # noqa: F811
    prediction = ImuMotionPrediction(drive.track, _config(drive))
    late = EPOCH + 60.0  # the drive's IMU ends at 50 s
    assert prediction.predict(late, late + DT, np.eye(4), DT) is None
    assert prediction.predict(EPOCH + 5, EPOCH + 5, np.eye(4), DT) is None
