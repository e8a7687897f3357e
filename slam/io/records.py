"""Typed records that every data source yields, independent of ROS versions and file formats."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# sensor_msgs/NavSatStatus values.
STATUS_NO_FIX = -1
STATUS_FIX = 0
STATUS_SBAS_FIX = 1
STATUS_GBAS_FIX = 2

# sensor_msgs/NavSatFix covariance types.
COVARIANCE_TYPE_UNKNOWN = 0
COVARIANCE_TYPE_APPROXIMATED = 1
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
COVARIANCE_TYPE_KNOWN = 3


@dataclass
class Scan:
    """One LiDAR sweep.

    `stamp` is `header.stamp` (the bag's record time only where `input.stamp_source` says so).
    `time` holds per-point seconds relative to `sweep_start`, the instant the sweep began; where
    `header.stamp` marks the start of the sweep, `sweep_start == stamp`.
    """

    stamp: float
    points: np.ndarray
    frame_id: str = ""
    intensity: np.ndarray | None = None
    ring: np.ndarray | None = None
    time: np.ndarray | None = None
    sweep_start: float | None = None
    topic: str = ""
    source_index: np.ndarray | None = None  # index of each point in the original message
    gravity: np.ndarray | None = (
        None  # unit vector of gravity in the scan's frame, where an IMU gave it
    )

    def __post_init__(self) -> None:
        if self.sweep_start is None:
            self.sweep_start = self.stamp

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def absolute_times(self) -> np.ndarray | None:
        """Per-point absolute time in seconds, or None where the source had no per-point time."""
        if self.time is None:
            return None
        return self.sweep_start + self.time


@dataclass
class ImuSample:
    """One `sensor_msgs/Imu` message; `orientation` (x, y, z, w) is None where the IMU gives none."""

    stamp: float
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    orientation: np.ndarray | None = None
    orientation_covariance: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    angular_velocity_covariance: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    linear_acceleration_covariance: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    frame_id: str = ""
    topic: str = ""


@dataclass
class GnssFix:
    """One `sensor_msgs/NavSatFix`, kept even without a fix: the consumer decides what to use."""

    stamp: float
    latitude: float
    longitude: float
    altitude: float
    status: int = STATUS_NO_FIX
    service: int = 0
    covariance: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    covariance_type: int = COVARIANCE_TYPE_UNKNOWN
    frame_id: str = ""
    topic: str = ""

    @property
    def has_position(self) -> bool:
        """True when the receiver reported a fix with finite coordinates."""
        return self.status >= STATUS_FIX and bool(
            np.isfinite([self.latitude, self.longitude, self.altitude]).all()
        )

    @property
    def horizontal_std(self) -> float:
        """Horizontal standard deviation in metres from the covariance (inf where unknown)."""
        if self.covariance_type == COVARIANCE_TYPE_UNKNOWN:
            return float("inf")
        var = float(self.covariance[0, 0] + self.covariance[1, 1])
        return float(np.sqrt(var / 2.0)) if np.isfinite(var) and var >= 0 else float("inf")


Record = Scan | ImuSample | GnssFix
