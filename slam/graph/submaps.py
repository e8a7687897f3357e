"""Submaps: consecutive scans grouped by distance travelled, their deskewed points downsampled in
the frame of the submap's first scan (its anchor), so that they move rigidly with that node."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.config.graph import SubmapAdvanced
from slam.geometry.voxel_hash import VoxelSet, first_in_voxel


@dataclass
class Submap:
    anchor: int  # scan node index
    last: int  # last scan node in the submap
    points: np.ndarray  # (M, 3), anchor frame
    intensity: np.ndarray | None

    def in_frame(self, anchor_pose: np.ndarray) -> np.ndarray:
        return self.points @ anchor_pose[:3, :3].T + anchor_pose[:3, 3]


class SubmapBuilder:
    """Feed every registered scan with its odometry pose; closed submaps accumulate in `submaps`."""

    def __init__(self, config: SubmapAdvanced) -> None:
        self.config = config
        self.submaps: list[Submap] = []
        self._anchor: int | None = None
        self._anchor_inv = np.eye(4)
        self._travelled = 0.0
        self._previous: np.ndarray | None = None
        self._chunks: list[tuple[np.ndarray, np.ndarray | None]] = []
        self._voxels = VoxelSet(config.voxel_size)
        self._last = -1

    def add(
        self, index: int, pose: np.ndarray, points: np.ndarray, intensity: np.ndarray | None
    ) -> None:
        if self._previous is not None:
            self._travelled += float(np.linalg.norm(pose[:3, 3] - self._previous[:3, 3]))
        self._previous = pose
        if self._anchor is None or self._travelled >= self.config.distance:
            self._close()
            self._anchor, self._anchor_inv, self._travelled = index, np.linalg.inv(pose), 0.0
        relative = self._anchor_inv @ pose
        keep = first_in_voxel(points, self.config.voxel_size)  # thin first, then move fewer
        local = points[keep] @ relative[:3, :3].T + relative[:3, 3]
        new = self._voxels.add(local)  # the first point of each voxel of the submap
        self._chunks.append((local[new], None if intensity is None else intensity[keep][new]))
        self._last = index

    def _close(self) -> None:
        if self._anchor is None or not self._chunks:
            return
        points = np.concatenate([p for p, _ in self._chunks])
        has_intensity = all(i is not None for _, i in self._chunks)
        intensity = np.concatenate([i for _, i in self._chunks]) if has_intensity else None
        self.submaps.append(Submap(self._anchor, self._last, points, intensity))
        self._chunks, self._voxels = [], VoxelSet(self.config.voxel_size)

    def finish(self) -> list[Submap]:
        self._close()
        self._anchor = None
        return self.submaps
