"""Gravity in each scan's frame from the accelerometer, so that filters can level themselves."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config.input import IDENTITY_ROTATION, InputConfig
from slam.io.records import ImuSample, Record, Scan


class GravityTracker:
    """The opposite of the mean specific force of the last `gravity_window` seconds of IMU
    samples, rotated into the LiDAR frame: gravity to a fraction of a degree for a ground
    vehicle's gentle accelerations."""

    def __init__(self, config: InputConfig) -> None:
        self.window = config.advanced.gravity_window
        self.to_lidar = Rotation.from_quat(config.imu_rotation or IDENTITY_ROTATION)
        self.recent: deque[tuple[float, np.ndarray]] = deque()

    def add(self, sample: ImuSample) -> None:
        self.recent.append((sample.stamp, sample.linear_acceleration))

    def at(self, stamp: float) -> np.ndarray | None:
        """Unit gravity vector for a scan stamped `stamp`, or None without recent samples."""
        while self.recent and self.recent[0][0] < stamp - self.window:
            self.recent.popleft()
        if not self.recent:
            return None
        force = self.to_lidar.apply(np.mean([a for _, a in self.recent], axis=0))
        norm = float(np.linalg.norm(force))
        return -force / norm if norm > 1.0 else None  # zeros are no reading


def attach_gravity(records: Iterable[Record], config: InputConfig) -> Iterator[Record]:
    """Pass records through, giving each scan its `gravity` where the IMU allows."""
    tracker = GravityTracker(config)
    for record in records:
        if isinstance(record, ImuSample):
            tracker.add(record)
        elif isinstance(record, Scan):
            record.gravity = tracker.at(record.stamp)
        yield record
