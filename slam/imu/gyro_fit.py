"""Which rotation takes the gyro's rates onto the registered ones: the IMU-to-LiDAR rotation the
data says, to hold against the configured one.

Over any span of time the LiDAR's registered rotation and the IMU's integrated one are the same
turn seen in two frames, so their mean rates over the span (rotation vector over duration) are
related by the mounting rotation R exactly: w_lidar = R (w_imu - bias). Spans of WINDOW seconds,
one starting at each scan, give many such pairs; the best R and bias in the least-squares sense is
a rotation-and-translation fit of the two point sets (Umeyama). A rotation about an axis the
motion never turns about is not determined: the spread of the registered rates along their
principal axes says which axes the drive excited.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from slam.geometry.alignment import umeyama
from slam.imu.gyro_attitude import GyroAttitude

WINDOW = 1.0  # s: long against the registration's rotation jitter, short against the turns
MIN_WINDOWS = 20


@dataclass
class RatePairs:
    """Mean body rates over the same spans: registered (LiDAR frame) and gyro (IMU frame)."""

    lidar: np.ndarray  # (K, 3) rad/s
    imu: np.ndarray  # (K, 3) rad/s


@dataclass
class GyroFit:
    """The rotation that fits, and how well it and the configured one fit."""

    rotation: Rotation  # IMU frame to LiDAR frame
    residual: float  # rad/s: RMS of the fitted rates' misfit (per window, all axes)
    configured_residual: float  # rad/s: the same with the configured rotation (bias refitted)
    excitation: np.ndarray  # (3,) rad/s: RMS of the registered rates along their principal axes
    axes: np.ndarray  # (3, 3) those principal axes (columns, LiDAR frame), largest first
    windows: int


def rate_pairs(
    stamps: np.ndarray,
    rotations: Rotation,
    attitude: GyroAttitude,
    offset: float = 0.0,
    window: float = WINDOW,
) -> RatePairs:
    """Pairs over spans from each scan to the first scan `window` seconds later; the IMU's
    stamps plus `offset` are on the LiDAR's clock. Spans the IMU does not cover are left out."""
    stamps = np.asarray(stamps, dtype=np.float64)
    end = np.searchsorted(stamps, stamps + window, side="left")
    start = np.flatnonzero(end < len(stamps))
    end = end[start]
    duration = stamps[end] - stamps[start]
    lidar = (rotations[start].inv() * rotations[end]).as_rotvec() / duration[:, None]
    imu, covered = attitude.mean_rates(stamps[start] - offset, stamps[end] - offset)
    return RatePairs(lidar[covered], imu[covered])


def misfit(pairs: RatePairs, rotation: Rotation) -> float:
    """RMS misfit of `rotation` with the best constant bias for it."""
    mapped = rotation.apply(pairs.imu)
    residual = pairs.lidar - mapped
    residual -= residual.mean(axis=0)
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


def fit_gyro_rotation(pairs: RatePairs, configured: Rotation) -> GyroFit | None:
    """The best rotation (and bias) for the pairs; None with fewer than MIN_WINDOWS of them."""
    if len(pairs.lidar) < MIN_WINDOWS:
        return None
    rotation, _ = umeyama(pairs.imu, pairs.lidar)
    centred = pairs.lidar - pairs.lidar.mean(axis=0)
    values, vectors = np.linalg.eigh(centred.T @ centred / len(centred))
    order = np.argsort(values)[::-1]
    return GyroFit(
        rotation=rotation,
        residual=misfit(pairs, rotation),
        configured_residual=misfit(pairs, configured),
        excitation=np.sqrt(np.clip(values[order], 0.0, None)),
        axes=vectors[:, order],
        windows=len(pairs.lidar),
    )
