"""The IMU's guess of the next scan's motion, for registration and deskewing: the rotation
integrated from the gyro, the translation at the last step's body-frame velocity.

A mower turning at a row end or bouncing over a rut changes its rotation faster than a
constant-velocity model follows; the gyro sees it. Its velocity changes slowly, so the last
registered step predicts the translation better than double-integrated accelerations would.
A MEMS gyro's bias (a few mrad/s) would cost more than a turn gains, so it is tracked: the
registered rotations, averaged over BIAS_TIME, tell the gyro how far off it reads.
"""

from __future__ import annotations

import gtsam
import numpy as np
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.imu_factors import STANDARD_GRAVITY, ImuTrack, imu_extrinsic, imu_params, preintegrate

BIAS_TIME = 10.0  # s: registered rotations averaged into the gyro bias (registration jitters)


class ImuMotionPrediction:
    def __init__(self, track: ImuTrack, config: SlamConfig) -> None:
        self.track = track
        extrinsic = imu_extrinsic(
            config.input.imu_rotation, config.imu.translation or (0.0, 0.0, 0.0)
        )
        self.to_imu = extrinsic[:3, :3].T  # LiDAR-frame rates into the IMU frame
        # gravity does not enter the rotation
        self.params = imu_params(config.imu, extrinsic, STANDARD_GRAVITY)
        self.gyro_bias = np.zeros(3)  # IMU frame, rad/s
        self.bias = gtsam.imuBias.ConstantBias()

    def update(self, t0: float, t1: float, registered: np.ndarray) -> None:
        """Learn the gyro bias from a registered step (4x4, sensor frame at t0) over [t0, t1]."""
        if t1 <= t0:
            return
        pim = preintegrate(self.track, t0, t1, self.params, self.bias)
        if pim is None:
            return
        residual = Rotation.from_matrix(registered[:3, :3].T @ pim.deltaRij().matrix())
        rate = self.to_imu @ residual.as_rotvec() / (t1 - t0)  # what the bias still adds
        weight = min(1.0, (t1 - t0) / BIAS_TIME)
        self.gyro_bias = self.gyro_bias + weight * rate
        self.bias = gtsam.imuBias.ConstantBias(np.zeros(3), self.gyro_bias)

    def predict(
        self, t0: float, t1: float, last_step: np.ndarray, last_dt: float
    ) -> np.ndarray | None:
        """The sensor's motion from t0 to t1 (4x4, in its frame at t0), or None where the IMU does
        not cover the interval; `last_step` took `last_dt` seconds."""
        if t1 <= t0 or last_dt <= 0:
            return None
        pim = preintegrate(self.track, t0, t1, self.params, self.bias)
        if pim is None:
            return None
        motion = np.eye(4)
        motion[:3, :3] = pim.deltaRij().matrix()
        motion[:3, 3] = last_step[:3, 3] * (t1 - t0) / last_dt
        return motion
