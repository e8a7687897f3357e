"""The IMU's orientation integrated from its gyro, at any instant the samples cover: what the
set-up checks compare with the registered rotations over the same spans of time."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from slam.imu.preintegration import MAX_GAP_PERIODS


@njit(cache=True, nogil=True)
def _integrated(rates: np.ndarray, dt: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """(n + 1, 4) quaternions x, y, z, w: the identity, then the identity turned by each
    interval's rotation vector rates[k] * dt[k] in turn (Hamilton products, right-multiplied)."""
    out = np.empty((rates.shape[0] + 1, 4))
    out[0] = (0.0, 0.0, 0.0, 1.0)
    for k in range(rates.shape[0]):
        vx, vy, vz = rates[k, 0] * dt[k], rates[k, 1] * dt[k], rates[k, 2] * dt[k]
        angle = np.sqrt(vx * vx + vy * vy + vz * vz)
        # sin(angle / 2) / angle, by its series where the division would lose precision
        s = np.sin(0.5 * angle) / angle if angle > 1e-6 else 0.5 - angle * angle / 48.0
        bx, by, bz, bw = vx * s, vy * s, vz * s, np.cos(0.5 * angle)
        x, y, z, w = out[k, 0], out[k, 1], out[k, 2], out[k, 3]
        out[k + 1, 0] = w * bx + x * bw + y * bz - z * by
        out[k + 1, 1] = w * by - x * bz + y * bw + z * bx
        out[k + 1, 2] = w * bz + x * by - y * bx + z * bw
        out[k + 1, 3] = w * bw - x * bx - y * by - z * bz
    return out


class GyroAttitude:
    """Orientation of the IMU frame relative to its first sample, the rate between two samples
    taken as their mean (the trapezoid rule)."""

    def __init__(self, stamps: np.ndarray, gyro: np.ndarray) -> None:
        if len(stamps) < 2:
            raise ValueError("GyroAttitude: needs two samples")
        self.stamps = np.asarray(stamps, dtype=np.float64)
        dt = np.diff(self.stamps)
        self.rates = 0.5 * (gyro[:-1] + gyro[1:])  # rad/s over each interval
        # integrated in one compiled pass: an hour of samples needs no more than the result
        self.at_samples = Rotation.from_quat(_integrated(self.rates, dt))
        self.gap = dt > MAX_GAP_PERIODS * float(np.median(dt))  # intervals with no coverage

    def at(self, times: np.ndarray) -> tuple[Rotation, np.ndarray]:
        """Orientations at `times` and whether the samples cover each (inside their span, not in
        a gap)."""
        times = np.asarray(times, dtype=np.float64)
        j = self._interval(times)
        since = np.clip(times - self.stamps[j], 0.0, None)
        rotations = self.at_samples[j] * Rotation.from_rotvec(self.rates[j] * since[:, None])
        return rotations, self._covered(times, j)

    def covers(self, times: np.ndarray) -> np.ndarray:
        """Whether the samples cover each of `times` (inside their span, not in a gap)."""
        times = np.asarray(times, dtype=np.float64)
        return self._covered(times, self._interval(times))

    def _interval(self, times: np.ndarray) -> np.ndarray:
        return np.clip(
            np.searchsorted(self.stamps, times, side="right") - 1, 0, len(self.rates) - 1
        )

    def _covered(self, times: np.ndarray, interval: np.ndarray) -> np.ndarray:
        return (times >= self.stamps[0]) & (times <= self.stamps[-1]) & ~self.gap[interval]

    def mean_rates(self, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3) mean body rate over each [t0, t1] (rotation vector over duration, IMU frame)
        and whether the samples cover both ends."""
        a, covered_a = self.at(t0)
        b, covered_b = self.at(t1)
        rates = (a.inv() * b).as_rotvec() / (np.asarray(t1) - np.asarray(t0))[:, None]
        return rates, covered_a & covered_b
