"""A planar trajectory (x, y, yaw over time), interpolated at any instant: where each beam of a
LaserScan was fired from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.geometry.trajectory import Trajectory


@dataclass
class PlanarTrack:
    stamps: np.ndarray  # (N,) increasing seconds
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray  # radians, unwrapped

    def __post_init__(self) -> None:
        order = np.argsort(self.stamps, kind="stable")
        keep = np.r_[True, np.diff(np.asarray(self.stamps)[order]) > 0]
        pick = order[keep]
        self.stamps = np.asarray(self.stamps, np.float64)[pick]
        self.x = np.asarray(self.x, np.float64)[pick]
        self.y = np.asarray(self.y, np.float64)[pick]
        self.yaw = np.unwrap(np.asarray(self.yaw, np.float64)[pick])

    def __len__(self) -> int:
        return int(self.stamps.size)

    def covers(self, t: np.ndarray, max_gap: float) -> np.ndarray:
        """Whether each instant lies within the track, between poses at most `max_gap` apart."""
        t = np.asarray(t)
        if len(self) < 2:
            return np.zeros(t.shape, bool)
        inside = (t >= self.stamps[0]) & (t <= self.stamps[-1])
        k = np.clip(np.searchsorted(self.stamps, t), 1, len(self) - 1)
        return inside & (self.stamps[k] - self.stamps[k - 1] <= max_gap)

    def pose_at(self, t: np.ndarray) -> np.ndarray:
        """(N, 3) x, y, yaw by linear interpolation (yaw along its unwrapped course)."""
        return np.column_stack([np.interp(t, self.stamps, v) for v in (self.x, self.y, self.yaw)])

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> PlanarTrack:
        """A 3D trajectory (a TUM file, our own estimate) seen from above."""
        if traj.orientations is None:
            raise ValueError(f"{traj.name}: the trajectory has no orientations")
        yaw = traj.orientations.as_euler("ZYX")[:, 0]
        return cls(traj.stamps, traj.positions[:, 0], traj.positions[:, 1], yaw)


def compose(pose: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Poses (N, 3) followed by a fixed offset (x, y, yaw) in their own frame."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.column_stack(
        [
            pose[:, 0] + c * offset[0] - s * offset[1],
            pose[:, 1] + s * offset[0] + c * offset[1],
            pose[:, 2] + offset[2],
        ]
    )
