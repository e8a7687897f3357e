"""The IMU-to-LiDAR time offset: how far the IMU's stamps sit from the LiDAR's clock, estimated
from the gyro against the registered rotations, and applied to the IMU's stamps where the config
asks (input.advanced.imu_time_offset).

The registered rotation from one scan to the next and the gyro's integrated over the same span,
shifted by a trial offset, agree best at the true offset: their rates (per axis, the gyro's
turned into the LiDAR frame) are compared over a grid of offsets within SEARCH, then on a finer
grid about the best, and the best is refined by a parabola through its neighbours. The misfit is
summed with a Huber loss: in a sudden turn the registration can miss one scan's rotation by more
than any offset explains, and a squared misfit would let that scan set the offset.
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
AGREEMENT = 0.003  # s between the two halves' estimates


@dataclass
class TimeOffset:
    """The offset to add to the IMU's stamps (s), None where no clear peak was found; and the
    same from each half of the drive, which must agree for the estimate to be trusted."""

    estimate: float | None
    correlation: float  # the peak's correlation of gyro and registered rates, 1 = identical
    halves: tuple[float | None, float | None] = (None, None)

    @property
    def consistent(self) -> bool:
        """Both halves found an offset, within AGREEMENT of each other: one sudden turn the
        registration followed late cannot pass for a clock offset."""
        first, second = self.halves
        return first is not None and second is not None and abs(first - second) <= AGREEMENT


def apply_imu_time_offset(records: Iterable[Record], offset: float) -> Iterator[Record]:
    """Records with every IMU sample's stamp moved by `offset` seconds onto the LiDAR's clock."""
    for record in records:
        if offset and isinstance(record, ImuSample):
            record = replace(record, stamp=record.stamp + offset)
        yield record


def _covered(
    starts: np.ndarray, ends: np.ndarray, attitude: GyroAttitude, offsets: np.ndarray
) -> np.ndarray:
    """Which scan intervals the gyro covers at every trial offset."""
    keep = np.ones(len(starts), bool)
    for offset in offsets:
        keep &= attitude.covers(starts - offset) & attitude.covers(ends - offset)
    return keep


def _misfit(
    lidar: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    attitude: GyroAttitude,
    rotation: Rotation,
    offset: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) registered rates minus the gyro's at one trial offset, their median taken off
    (the gyro's bias); and the gyro's rates. One offset at a time, so that an hour's scans
    never need a (offsets, scans) array of rotations."""
    rates = rotation.apply(attitude.mean_rates(starts - offset, ends - offset)[0])
    residual = lidar - rates
    return residual - np.median(residual, axis=0), rates


def _misfit_lengths(
    lidar: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    attitude: GyroAttitude,
    rotation: Rotation,
    offsets: np.ndarray,
) -> np.ndarray:
    """(O, K) lengths of the misfit at each trial offset."""
    lengths = np.empty((len(offsets), len(starts)))
    for row, offset in zip(lengths, offsets, strict=True):
        row[:] = np.linalg.norm(_misfit(lidar, starts, ends, attitude, rotation, offset)[0], axis=1)
    return lengths


def _huber(r: np.ndarray, scale: float) -> np.ndarray:
    """Summed Huber loss of the misfits' lengths `r` (O, K), per offset: quadratic up to
    `scale`, linear beyond, so that a scan the registration got wrong in a sudden turn cannot
    pull the offset to itself."""
    return np.sum(np.where(r <= scale, 0.5 * r**2, scale * (r - 0.5 * scale)), axis=1)


def _correlation(lidar: np.ndarray, rates: np.ndarray) -> float:
    """Correlation of two (K, 3) rate series about their means, 1 = identical."""
    a = lidar - lidar.mean(axis=0)
    b = rates - rates.mean(axis=0)
    return float(np.sum(a * b) / np.sqrt(np.sum(a**2) * np.sum(b**2)))


def _peak(offsets: np.ndarray, costs: np.ndarray) -> tuple[float, int, bool]:
    """Best offset (parabola through the cheapest grid point and its neighbours), that point's
    index, and whether it lies inside the grid (not on an end)."""
    i = int(np.argmin(costs))
    if i == 0 or i == len(costs) - 1:
        return float(offsets[i]), i, False
    left, mid, right = costs[i - 1 : i + 2]
    curvature = left - 2 * mid + right
    shift = 0.5 * (left - right) / curvature if curvature > 0 else 0.0
    step = offsets[1] - offsets[0]
    return float(offsets[i] + shift * step), i, True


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
    best, correlation = _best_offset(stamps, rotations, attitude, rotation)
    half = len(stamps) // 2
    halves = tuple(
        _best_offset(stamps[part], rotations[part], attitude, rotation)[0]
        for part in (slice(0, half + 1), slice(half, None))
    )
    if best is None:
        return TimeOffset(None, correlation)
    return TimeOffset(
        configured + best,
        correlation,
        tuple(None if h is None else configured + h for h in halves),
    )


def _best_offset(
    stamps: np.ndarray, rotations: Rotation, attitude: GyroAttitude, rotation: Rotation
) -> tuple[float | None, float]:
    """The offset (s) that best fits, or None, and the correlation there."""
    if len(stamps) < MIN_INTERVALS + 1:
        return None, float("nan")
    starts, ends = stamps[:-1], stamps[1:]
    lidar = (rotations[:-1].inv() * rotations[1:]).as_rotvec() / (ends - starts)[:, None]
    coarse = np.arange(-SEARCH, SEARCH + 1e-12, COARSE_STEP)
    keep = _covered(starts, ends, attitude, coarse)
    if keep.sum() < MIN_INTERVALS:
        return None, float("nan")
    spans = lidar[keep], starts[keep], ends[keep], attitude, rotation
    lengths = _misfit_lengths(*spans, coarse)
    # the loss turns linear beyond three times the typical misfit at the best offset
    scale = 3.0 * float(np.median(lengths[np.argmin(np.median(lengths, axis=1))]))
    best, i, inside = _peak(coarse, _huber(lengths, scale))
    residual, rates = _misfit(*spans, coarse[i])
    correlation = _correlation(residual + rates, rates)  # the registered rates, kept
    if not inside or correlation < MIN_CORRELATION:
        return None, correlation
    fine = best + np.arange(-COARSE_STEP, COARSE_STEP + 1e-12, FINE_STEP)
    keep = _covered(starts, ends, attitude, fine)
    if keep.sum() < MIN_INTERVALS:
        return None, correlation
    spans = lidar[keep], starts[keep], ends[keep], attitude, rotation
    lengths = _misfit_lengths(*spans, fine)
    best, _, inside = _peak(fine, _huber(lengths, scale))
    return (best if inside else None), correlation
