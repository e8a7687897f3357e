"""The IMU's motion prediction for registration: in a turn it follows the rotation that a
constant-velocity guess misses; a registration that slips along a row for a moment is not
carried on as velocity, because the accelerometer says the vehicle did not speed up; where the
IMU is silent it gives way."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.imu.preintegration import ImuTrack
from slam.io.records import ImuSample
from slam.odometry.imu_prediction import ImuMotionPrediction
from tests.slam.imu.simulated_drive import EPOCH, Drive

DT = 0.1


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(a[:3, :3].T @ b[:3, :3]).magnitude()))


def _config(drive: Drive) -> SlamConfig:  # noqa: F811
    config = SlamConfig()
    config.imu.translation = tuple(drive.config.imu.offset)
    return config


class _Odometry:
    """The drive as the odometry sees it: poses relative to the first, gravity in that frame as
    the mapper measures it (the mean specific force of the half second before, bias and all)."""

    def __init__(self, drive: Drive, start: float, jitter: float = 0.0) -> None:  # noqa: F811
        self.drive, self.start, self.jitter = drive, start, jitter
        self.origin = np.linalg.inv(drive.pose(start))
        recent = (drive.track.stamps > start - 0.5) & (drive.track.stamps <= start)
        force = drive.track.accel[recent].mean(axis=0)
        self.down = -force / np.linalg.norm(force)

    def pose(self, t: float) -> np.ndarray:
        return self.origin @ self.drive.pose(t)

    def registered(self, t: float) -> np.ndarray:
        """The pose as registration gives it: off by `jitter` (m, per axis), the same each time
        it is asked for the same instant."""
        pose = self.pose(t)
        rng = np.random.default_rng(round((t - EPOCH) * 1e4))
        pose[:3, 3] += rng.normal(0.0, self.jitter, 3)
        return pose

    def learnt(self, until: float, levelled: bool = True) -> ImuMotionPrediction:
        """A prediction levelled at the start (or without gravity: no accelerometer reading
        before the first scan) and fed the registered steps up to `until`."""
        prediction = ImuMotionPrediction(self.drive.track, _config(self.drive))
        prediction.level(self.down if levelled else None, self.start)
        for k in range(round((until - self.start) / DT)):  # counted: stamps near 1.7e9 round
            a = self.start + k * DT
            prediction.update(a, a + DT, self.registered(a), self.registered(a + DT))
        return prediction


@pytest.mark.parametrize("start", [36.0047, 38.0047, 44.0041])
def test_prediction_follows_the_motion_better_than_constant_velocity(
    drive: Drive,  # noqa: F811
    start: float,
) -> None:
    t0 = EPOCH + start
    odometry = _Odometry(drive, t0 - 30.0, jitter=0.002)  # a registration's millimetres
    last = np.linalg.inv(odometry.registered(t0 - DT)) @ odometry.registered(t0)
    truth = np.linalg.inv(odometry.pose(t0)) @ odometry.pose(t0 + DT)
    first = ImuMotionPrediction(drive.track, _config(drive)).predict(
        t0, t0 + DT, odometry.pose(t0), last, DT
    )
    prediction = odometry.learnt(t0)  # 30 s of registered steps before: the bias is learnt
    predicted = prediction.predict(t0, t0 + DT, odometry.pose(t0), last, DT)
    assert predicted is not None and first is not None
    error = _angle_deg(predicted, truth)
    assert error < 0.01  # the gyro's noise over 0.1 s
    assert error < 0.5 * _angle_deg(first, truth)  # before learning its bias, the gyro is off
    if _angle_deg(last, truth) > 0.05:  # where the turn rate changes
        assert error < 0.5 * _angle_deg(last, truth)
    # the accelerometer's velocity averages the registration's jitter out; the last step has it
    assert np.linalg.norm(predicted[:3, 3] - truth[:3, 3]) < 0.001
    assert np.linalg.norm(last[:3, 3] - truth[:3, 3]) > 0.002


def test_a_slip_along_the_row_is_not_carried_on_as_velocity(drive: Drive) -> None:  # noqa: F811
    """Where the scan says little along the row, the registration ends up near the predicted
    pose, a few millimetres ahead each scan (here 5 mm for 15 scans). Predicting the last step
    again carries each slip into the next, so the steps grow (0.6 m in 1.5 s); the
    accelerometer's velocity takes a tenth of each."""
    t0 = EPOCH + 20.0047  # driving straight along the row
    odometry = _Odometry(drive, t0 - 15.0)
    prediction = odometry.learnt(t0)
    slip = 0.005
    pose, last, a = odometry.pose(t0), None, t0
    for _ in range(15):
        truth = np.linalg.inv(odometry.pose(a)) @ odometry.pose(a + DT)
        step = prediction.predict(a, a + DT, pose, truth if last is None else last, DT)
        assert step is not None
        ahead = step.copy()
        ahead[:3, 3] += slip * step[:3, 3] / np.linalg.norm(step[:3, 3])
        prediction.update(a, a + DT, pose, pose @ ahead)
        pose, last, a = pose @ ahead, ahead, a + DT
    error = np.linalg.norm(pose[:3, 3] - odometry.pose(a)[:3, 3])
    assert 15 * slip <= error < 0.2  # constant velocity: 15 * 5 mm + 5 * (1 + ... + 15) mm
    truth = np.linalg.inv(odometry.pose(a)) @ odometry.pose(a + DT)
    step = prediction.predict(a, a + DT, pose, last, DT)
    assert step is not None
    assert np.linalg.norm(step[:3, 3] - truth[:3, 3]) < 0.2 * 15 * slip  # constant velocity: 15 x


def test_without_gravity_the_last_step_predicts_the_translation(drive: Drive) -> None:  # noqa: F811
    t0 = EPOCH + 20.0047
    odometry = _Odometry(drive, t0 - 1.0)
    prediction = odometry.learnt(t0, levelled=False)
    last = np.array(np.eye(4))
    last[:3, 3] = [0.03, 0.0, 0.0]
    predicted = prediction.predict(t0, t0 + DT / 2, odometry.pose(t0), last, DT)
    assert predicted is not None
    np.testing.assert_allclose(predicted[:3, 3], [0.015, 0.0, 0.0], atol=1e-6)  # stamps ~1.7e9


def test_no_prediction_where_the_imu_is_silent(drive: Drive) -> None:  # noqa: F811
    prediction = ImuMotionPrediction(drive.track, _config(drive))
    late = EPOCH + 60.0  # the drive's IMU ends at 50 s
    assert prediction.predict(late, late + DT, np.eye(4), np.eye(4), DT) is None
    assert prediction.predict(EPOCH + 5, EPOCH + 5, np.eye(4), np.eye(4), DT) is None


def test_a_configured_gravity_is_the_one_the_prediction_levels_with(drive: Drive) -> None:  # noqa: F811
    """imu.advanced.gravity sets the magnitude for the factors; the prediction must add the same
    one, or the two disagree by the accelerometer's scale error, every second of the drive."""
    config = _config(drive)
    config.imu.advanced.gravity = 9.7
    prediction = ImuMotionPrediction(drive.track, config)
    down = np.array([0.0, 0.0, -1.0])
    prediction.level(down, EPOCH + 10.0)
    assert prediction.gravity is not None
    np.testing.assert_allclose(prediction.gravity, 9.7 * down)


def test_the_deskew_rotations_do_not_lag_a_shaking_sensor() -> None:
    """A sensor rolling 0.02 rad at 5 Hz, its gyro at 200 Hz: the rotation from each instant of
    a sweep into the frame at its end must be the true one to 0.3 milliradians; a
    rate held until the next sample lags half a sample and misses by milliradians."""
    amplitude, frequency = 0.02, 5.0

    def roll(t: np.ndarray) -> np.ndarray:
        return amplitude * np.sin(2 * np.pi * frequency * t)

    track = ImuTrack()
    for t in np.arange(0.0, 2.0, 0.005):
        rate = amplitude * 2 * np.pi * frequency * np.cos(2 * np.pi * frequency * t)
        track.add(ImuSample(EPOCH + t, np.array([rate, 0.0, 0.0]), np.array([0.0, 0.0, 9.81])))
    reference = 1.0 + 0.0023  # between samples
    instants = reference - np.linspace(0.0, 0.1, 41)
    turning = ImuMotionPrediction(track, SlamConfig()).turning(EPOCH + reference)
    assert turning is not None
    measured = Rotation.from_matrix(turning(EPOCH + instants))
    true = Rotation.from_rotvec(np.c_[roll(instants) - roll(reference), np.zeros((41, 2))])
    assert np.max((true.inv() * measured).magnitude()) < 3e-4
