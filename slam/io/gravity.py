"""Gravity in each scan's frame from the accelerometer, so that filters can level themselves."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config.input import InputConfig
from slam.io.records import ImuSample, Record, Scan


def attach_gravity(records: Iterable[Record], config: InputConfig) -> Iterator[Record]:
    """Pass records through; give each scan `gravity`: the opposite of the mean specific force of
    the IMU samples of the last `gravity_window` seconds, rotated into the LiDAR frame. For a
    ground vehicle's gentle accelerations this is gravity to a fraction of a degree."""
    to_lidar = Rotation.from_quat(config.imu_rotation)
    recent: deque[tuple[float, np.ndarray]] = deque()
    for record in records:
        if isinstance(record, ImuSample):
            recent.append((record.stamp, record.linear_acceleration))
        elif isinstance(record, Scan) and recent:
            while recent and recent[0][0] < record.stamp - config.gravity_window:
                recent.popleft()
            if recent:
                force = to_lidar.apply(np.mean([a for _, a in recent], axis=0))
                norm = float(np.linalg.norm(force))
                if norm > 1.0:  # a real accelerometer reading, not zeros
                    record.gravity = -force / norm
        yield record
