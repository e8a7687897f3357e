"""IMU samples with NaN or inf readings, skipped and counted before anything integrates them.

One NaN gyro reading reached Sophus inside KISS-ICP's deskew as a non-orthogonal rotation, a
native assertion that aborted the process (exit 134, and a study's Dask worker with it). A bad
sample is dropped and the samples around it cover its interval (the IMU's gaps are checked
where it is integrated). An IMU with no good sample left is unusable: the run goes on without
it (it only guides the registration and levels the filters), with a warning, unless
`imu.enabled` asks for IMU factors: then a result without them is not what was asked for, and
the run is refused.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from slam.config import SlamConfig
from slam.errors import SlamError
from slam.io.records import ImuSample, Record

if TYPE_CHECKING:
    from slam.imu.preintegration import ImuTrack


def is_finite(sample: ImuSample) -> bool:
    return bool(
        np.isfinite(sample.stamp)
        and np.isfinite(sample.angular_velocity).all()
        and np.isfinite(sample.linear_acceleration).all()
    )


def skip_nonfinite_imu(records: Iterable[Record], counts: dict[str, int]) -> Iterator[Record]:
    """Pass records through but the IMU samples with NaN or inf readings, counted in `counts`'
    `imu_samples` (read) and `imu_bad_samples` (skipped)."""
    for record in records:
        if isinstance(record, ImuSample):
            counts["imu_samples"] += 1
            if not is_finite(record):
                counts["imu_bad_samples"] += 1
                continue
        yield record


def imu_unusable(counts: dict[str, int]) -> bool:
    """The input had IMU samples and none was good."""
    return counts["imu_samples"] > 0 and counts["imu_bad_samples"] == counts["imu_samples"]


def require_imu(
    counts: dict[str, int],
    config: SlamConfig,
    path: Path,
    scan_stamps: Sequence[float],
    imu: ImuTrack,
) -> None:
    """Refuse a run whose config asks for IMU factors when the IMU is unusable: every sample
    bad, or none within the scans' time span (an IMU on another clock)."""
    if not config.imu.enabled:
        return
    if imu_unusable(counts):
        raise SlamError(
            f"{path}: imu.enabled asks for IMU factors, but all {counts['imu_samples']} IMU "
            f"samples hold NaN or inf readings (set imu.enabled: false to map without them)"
        )
    stamps = imu.stamps
    t0, t1 = scan_stamps[0], scan_stamps[-1]
    if len(stamps) and not np.any((stamps >= t0) & (stamps <= t1)):
        raise SlamError(
            f"{path}: imu.enabled asks for IMU factors, but none of the {len(stamps)} IMU samples "
            f"({stamps[0]:.3f}-{stamps[-1]:.3f} s) falls within the scans ({t0:.3f}-{t1:.3f} s): "
            "another clock? (set imu.enabled: false to map without them)"
        )
