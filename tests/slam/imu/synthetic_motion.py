"""A synthetic drive for the set-up checks: a vehicle that drives, stops, turns on the spot about
the vertical and drives on, with roll and pitch wobble on rough ground; the registered poses at
scan rate with the registration's jitter, and the IMU's body rates and specific forces at IMU
rate with noise and bias."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, RotationSpline


@dataclass
class Motion:
    scan_stamps: np.ndarray
    registered: Rotation  # LiDAR to world at each scan, with jitter
    imu_stamps: np.ndarray
    gyro: np.ndarray  # (M, 3) rad/s in the LiDAR frame, with noise and bias
    positions: np.ndarray | None = None  # (N, 3) registered, with jitter
    accel: np.ndarray | None = None  # (M, 3) m/s^2 specific force in the LiDAR frame

    def poses(self) -> np.ndarray:
        """(N, 4, 4) registered poses (at the origin where no positions are given)."""
        poses = np.tile(np.eye(4), (len(self.scan_stamps), 1, 1))
        poses[:, :3, :3] = self.registered.as_matrix()
        if self.positions is not None:
            poses[:, :3, 3] = self.positions
        return poses


def synthetic_motion(seconds: float = 40.0, wobble: float = 0.03, seed: int = 0) -> Motion:
    """Yaw turns of 90 degrees on the spot every 10 s (smooth, two seconds long), driving at
    1 m/s in between with a second to stop and one to start; roll and pitch wobble of `wobble`
    rad at a few hertz (0: flat ground)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds + 1.0, 0.005)
    phase = (t % 10.0) - 6.0  # a turn from 6 s to 8 s of every 10 s
    ramp = np.clip(phase / 2.0, 0.0, 1.0)
    smooth = ramp - np.sin(2 * np.pi * ramp) / (2 * np.pi)  # zero rate and acceleration at ends
    yaw = 0.5 * np.pi * (np.floor(t / 10.0) + smooth)
    roll = wobble * (np.sin(2 * np.pi * 3.1 * t) + 0.5 * np.sin(2 * np.pi * 0.7 * t + 1.0))
    pitch = wobble * (np.sin(2 * np.pi * 4.3 * t + 2.0) + 0.5 * np.sin(2 * np.pi * 1.1 * t))
    spline = RotationSpline(t, Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll]))
    scans = np.arange(0.2, seconds, 0.1)
    jitter = Rotation.from_rotvec(rng.normal(0.0, 7e-4, (len(scans), 3)))
    imu_stamps = np.arange(0.0, seconds + 0.5, 0.005)
    rates = spline(imu_stamps, 1)  # body frame
    gyro = rates + rng.normal(0.0, 2e-3, 3) + rng.normal(0.0, 3e-3, rates.shape)
    cycle = t % 10.0
    stop, start = np.clip(cycle - 5.0, 0.0, 1.0), np.clip(cycle - 8.0, 0.0, 1.0)
    speed = np.where(cycle < 8.0, 1.0 - stop**2 * (3 - 2 * stop), start**2 * (3 - 2 * start))
    velocity = speed[:, None] * np.c_[np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)]
    dt = np.diff(t)[:, None]
    position = np.r_[np.zeros((1, 3)), np.cumsum(0.5 * (velocity[1:] + velocity[:-1]) * dt, axis=0)]
    world_force = np.gradient(velocity, t, axis=0) + [0.0, 0.0, 9.81]
    force = spline(t).inv().apply(world_force)
    accel = np.stack([np.interp(imu_stamps, t, f) for f in force.T], axis=1)
    accel += rng.normal(0.0, 0.05, 3) + rng.normal(0.0, 0.02, accel.shape)
    registered = np.stack([np.interp(scans, t, p) for p in position.T], axis=1)
    registered += rng.normal(0.0, 0.003, registered.shape)
    return Motion(scans, spline(scans) * jitter, imu_stamps, gyro, registered, accel)
