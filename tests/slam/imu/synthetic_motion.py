"""A synthetic drive for the set-up checks: turns about the vertical at row ends and, on rough
ground, roll and pitch wobble; the registered rotations at scan rate with the registration's
jitter, and the gyro's body rates at IMU rate with noise and bias."""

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


def synthetic_motion(seconds: float = 40.0, wobble: float = 0.03, seed: int = 0) -> Motion:
    """Yaw turns of 90 degrees every 10 s (smooth, a second or two long); roll and pitch wobble
    of `wobble` rad at a few hertz (0: flat ground)."""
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
    return Motion(scans, spline(scans) * jitter, imu_stamps, gyro)
