"""The IMU-to-LiDAR time offset: how far the IMU's stamps sit from the LiDAR's clock, estimated
from the gyro against the registered rotations, and applied to the IMU's stamps where the config
asks (input.imu_time_offset).

The registered rotation from one scan to the next and the gyro's integrated over the same span,
shifted by a trial offset, agree best at the true offset: their rates (per axis, the gyro's
turned into the LiDAR frame) are correlated over a grid of offsets within SEARCH, then on a finer
grid about the best, and the peak is refined by a parabola through its neighbours.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from slam.imu.gyro_attitude import GyroAttitude
from slam.io.records import ImuSample, Record

SEARCH = 0.1  # s either side of the configured offset
COARSE_STEP = 0.004  # s: finer than the correlation peak is wide (about a scan period)
FINE_STEP = 0.0005  # s
MIN_CORRELATION = 0.5  # below: the rates do not agree at any offset (no turns, wrong rotation)
MIN_INTERVALS = 50


@dataclass
class TimeOffset:
    """The offset to add to the IMU's stamps (s), None where no clear peak was found."""

    estimate: float | None
    correlation: float  # the peak's correlation of gyro and registered rates, 1 = identical


def apply_imu_time_offset(records: Iterable[Record], offset: float) -> Iterator[Record]:
    """Records with every IMU sample's stamp moved by `offset` seconds onto the LiDAR's clock."""
    for record in records:
        if offset and isinstance(record, ImuSample):
            record = replace(record, stamp=record.stamp + offset)
        yield record


def _correlations(
    lidar: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    attitude: GyroAttitude,
    rotation: Rotation,
    offsets: np.ndarray,
) -> np.ndarray:
    """Correlation of the registered rates with the gyro's at each trial offset, over the scan
    intervals the gyro covers at all of them."""
    t0 = (starts[None, :] - offsets[:, None]).ravel()
    t1 = (ends[None, :] - offsets[:, None]).ravel()
    rates, covered = attitude.mean_rates(t0, t1)
    rates = rotation.apply(rates).reshape(len(offsets), len(starts), 3)
    keep = covered.reshape(len(offsets), len(starts)).all(axis=0)
    if keep.sum() < MIN_INTERVALS:
        return np.full(len(offsets), np.nan)
    a = lidar[keep] - lidar[keep].mean(axis=0)
    b = rates[:, keep] - rates[:, keep].mean(axis=1, keepdims=True)
    dot = np.einsum("kc,okc->o", a, b)
    return dot / np.sqrt(np.sum(a**2) * np.einsum("okc,okc->o", b, b))


def _peak(offsets: np.ndarray, scores: np.ndarray) -> tuple[float, float, bool]:
    """Best offset (parabola through the best grid point and its neighbours), its score and
    whether it lies inside the grid (not on an end)."""
    i = int(np.nanargmax(scores))
    if i == 0 or i == len(scores) - 1:
        return float(offsets[i]), float(scores[i]), False
    left, mid, right = scores[i - 1 : i + 2]
    curvature = left - 2 * mid + right
    shift = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
    step = offsets[1] - offsets[0]
    return float(offsets[i] + shift * step), float(mid), True


def estimate_time_offset(
    stamps: np.ndarray,
    rotations: Rotation,
    attitude: GyroAttitude,
    rotation: Rotation,
    configured: float = 0.0,
) -> TimeOffset:
    """The offset to add to the IMU's original stamps, searched within SEARCH of `configured`
    (the attitude's stamps already carry it); `rotation` turns the gyro into the LiDAR frame."""
    stamps = np.asarray(stamps, dtype=np.float64)
    if len(stamps) < MIN_INTERVALS + 1:
        return TimeOffset(None, float("nan"))
    starts, ends = stamps[:-1], stamps[1:]
    lidar = (rotations[:-1].inv() * rotations[1:]).as_rotvec() / (ends - starts)[:, None]
    coarse = np.arange(-SEARCH, SEARCH + 1e-12, COARSE_STEP)
    scores = _correlations(lidar, starts, ends, attitude, rotation, coarse)
    if not np.isfinite(scores).any():
        return TimeOffset(None, float("nan"))
    best, score, inside = _peak(coarse, scores)
    if not inside or score < MIN_CORRELATION:
        return TimeOffset(None, score)
    fine = best + np.arange(-COARSE_STEP, COARSE_STEP + 1e-12, FINE_STEP)
    best, score, inside = _peak(fine, _correlations(lidar, starts, ends, attitude, rotation, fine))
    return TimeOffset(configured + best if inside else None, score)
