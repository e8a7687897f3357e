"""The IMU's orientation integrated from its gyro, at any instant the samples cover: what the
set-up checks compare with the registered rotations over the same spans of time."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from slam.imu.preintegration import MAX_GAP_PERIODS


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a * b of (n, 4) quaternions x, y, z, w."""
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=1,
    )


def cumulative_product(steps: Rotation) -> Rotation:
    """steps[0] * steps[1] * ... * steps[k] for every k, in log2(n) vectorised products (a
    prefix scan) instead of a Python loop over every sample."""
    quats = steps.as_quat()
    shift = 1
    while shift < len(quats):
        quats = np.concatenate([quats[:shift], quaternion_product(quats[:-shift], quats[shift:])])
        shift *= 2
    return Rotation.from_quat(quats)


class GyroAttitude:
    """Orientation of the IMU frame relative to its first sample, the rate between two samples
    taken as their mean (the trapezoid rule)."""

    def __init__(self, stamps: np.ndarray, gyro: np.ndarray) -> None:
        if len(stamps) < 2:
            raise ValueError("GyroAttitude: needs two samples")
        self.stamps = np.asarray(stamps, dtype=np.float64)
        dt = np.diff(self.stamps)
        self.rates = 0.5 * (gyro[:-1] + gyro[1:])  # rad/s over each interval
        steps = Rotation.from_rotvec(self.rates * dt[:, None])
        self.at_samples = cumulative_product(Rotation.concatenate([Rotation.identity(), steps]))
        self.gap = dt > MAX_GAP_PERIODS * float(np.median(dt))  # intervals with no coverage

    def at(self, times: np.ndarray) -> tuple[Rotation, np.ndarray]:
        """Orientations at `times` and whether the samples cover each (inside their span, not in
        a gap)."""
        times = np.asarray(times, dtype=np.float64)
        j = np.clip(np.searchsorted(self.stamps, times, side="right") - 1, 0, len(self.rates) - 1)
        covered = (times >= self.stamps[0]) & (times <= self.stamps[-1]) & ~self.gap[j]
        since = np.clip(times - self.stamps[j], 0.0, None)
        return self.at_samples[j] * Rotation.from_rotvec(self.rates[j] * since[:, None]), covered

    def mean_rates(self, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3) mean body rate over each [t0, t1] (rotation vector over duration, IMU frame)
        and whether the samples cover both ends."""
        a, covered_a = self.at(t0)
        b, covered_b = self.at(t1)
        rates = (a.inv() * b).as_rotvec() / (np.asarray(t1) - np.asarray(t0))[:, None]
        return rates, covered_a & covered_b
