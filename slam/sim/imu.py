"""An IMU rigidly mounted on the LiDAR: gyro and accelerometer with white noise and drifting bias."""

from __future__ import annotations

import numpy as np

from slam.io.records import ImuSample
from slam.sim.config import ImuConfig
from slam.sim.trajectory import GRAVITY, Trajectory


class Imu:
    """Samples at `rate_hz`; the true specific force and body rate plus noise and bias.

    The IMU sits at `offset` in the LiDAR frame, its frame turned by `rotation` (IMU to LiDAR);
    rates and specific forces are expressed in the IMU frame, as its chip reports them.
    """

    def __init__(self, config: ImuConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.dt = 1.0 / config.rate_hz
        self.gyro_bias = rng.normal(0.0, config.gyro_bias, 3)
        self.accel_bias = rng.normal(0.0, config.accel_bias, 3)
        self.offset = np.asarray(config.offset, dtype=np.float64)
        mounting = config.mounting()
        # None for an IMU aligned with the LiDAR: its readings are then left bit for bit as they are
        self.lidar_to_imu = None if mounting.magnitude() == 0.0 else mounting.inv()

    def true_measurements(
        self, trajectory: Trajectory, times: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free body rates and specific forces (N, 3) at `times`."""
        _, acc = trajectory.point_velocity_and_acceleration(times, self.offset)
        rot = trajectory.rotation(times)
        specific_force = rot.inv().apply(acc - GRAVITY)
        rate = trajectory.angular_velocity(times)
        if self.lidar_to_imu is None:
            return rate, specific_force
        return self.lidar_to_imu.apply(rate), self.lidar_to_imu.apply(specific_force)

    def samples(self, trajectory: Trajectory, times: np.ndarray) -> list[ImuSample]:
        """Measurements at `times` (consecutive, spaced `dt`), advancing the bias random walks."""
        c = self.config
        gyro, accel = self.true_measurements(trajectory, times)
        n = len(times)
        sqrt_rate = np.sqrt(c.rate_hz)
        gyro_var = (c.gyro_noise * sqrt_rate) ** 2
        accel_var = (c.accel_noise * sqrt_rate) ** 2
        walk = np.sqrt(self.dt)
        gyro_bias = self.gyro_bias + np.cumsum(
            self.rng.normal(0.0, c.gyro_bias_walk * walk, (n, 3)), axis=0
        )
        accel_bias = self.accel_bias + np.cumsum(
            self.rng.normal(0.0, c.accel_bias_walk * walk, (n, 3)), axis=0
        )
        if n:
            self.gyro_bias, self.accel_bias = gyro_bias[-1].copy(), accel_bias[-1].copy()
        gyro = gyro + gyro_bias + self.rng.normal(0.0, np.sqrt(gyro_var), (n, 3))
        accel = accel + accel_bias + self.rng.normal(0.0, np.sqrt(accel_var), (n, 3))
        return [
            ImuSample(
                stamp=float(times[k]),
                angular_velocity=gyro[k],
                linear_acceleration=accel[k],
                orientation=None,
                angular_velocity_covariance=np.eye(3) * gyro_var,
                linear_acceleration_covariance=np.eye(3) * accel_var,
                frame_id=c.frame_id,
            )
            for k in range(n)
        ]
