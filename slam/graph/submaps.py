"""Submaps: consecutive scans grouped by distance travelled, their deskewed points downsampled in
the frame of the submap's first scan (its anchor), so that they move rigidly with that node.

Where `remove_moving` is on, the voxels are tested for being seen through (slam/graph/transient.py):
every third scan tests those of the submap being built and of the one before it (which it still
sees), and a new voxel is also tested by the last testing scans before it. A submap keeps the
voxels that were not transient once the scans after it have moved on; what is held stays bounded
(two submaps and a few range images), whatever the length of the drive. Where `keep` writes the
closed submaps to disk (slam/graph/submap_spill.py), the whole stays bounded."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from slam.config.graph import SubmapAdvanced
from slam.geometry.voxel_hash import VoxelSet, first_in_voxel
from slam.graph.transient import EARLIER, TEST_EVERY, RangeImage, Visibility


@dataclass
class Submap:
    anchor: int  # scan node index
    last: int  # last scan node in the submap
    points: np.ndarray  # (M, 3), anchor frame
    intensity: np.ndarray | None
    node: np.ndarray | None = None  # (M,) the scan node whose points first filled each voxel

    def in_frame(self, anchor_pose: np.ndarray) -> np.ndarray:
        return self.points @ anchor_pose[:3, :3].T + anchor_pose[:3, 3]


@dataclass
class _Growing:
    """A submap still taking points, or still being looked at by the scans after it."""

    anchor: int
    anchor_inv: np.ndarray  # odometry frame to anchor frame
    voxels: VoxelSet
    last: int = -1
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    intensity: list[np.ndarray | None] = field(default_factory=list)
    nodes: list[np.ndarray] = field(default_factory=list)
    visibility: Visibility = field(default_factory=Visibility)

    def add(self, local: np.ndarray, intensity: np.ndarray | None, node: int) -> int:
        """Index of the first of the points added (those of scan node `node`)."""
        start = len(self.points)
        new = self.voxels.add(local)  # the first point of each voxel of the submap
        self.points = np.concatenate([self.points, local[new]])
        self.intensity.append(None if intensity is None else intensity[new])
        self.nodes.append(np.full(len(new), node, np.int64))
        self.visibility.grow(len(new))
        return start

    def observe(self, image: RangeImage, pose: np.ndarray, start: int = 0) -> None:
        to_scan = np.linalg.inv(self.anchor_inv @ pose)
        self.visibility.observe(image, self.points, to_scan, start)

    def closed(self, remove_moving: bool) -> Submap:
        keep = self.visibility.kept() if remove_moving else slice(None)
        has_intensity = all(i is not None for i in self.intensity)
        intensity = np.concatenate(self.intensity)[keep] if has_intensity else None
        nodes = np.concatenate(self.nodes) if self.nodes else np.zeros(0, np.int64)
        return Submap(self.anchor, self.last, self.points[keep], intensity, nodes[keep])


class SubmapBuilder:
    """Feed every registered scan with its odometry pose; closed submaps accumulate in `submaps`,
    each as `keep` returns it (e.g. written to disk) where it is given."""

    def __init__(
        self, config: SubmapAdvanced, keep: Callable[[Submap], Submap] | None = None
    ) -> None:
        self.config = config
        self.keep = keep
        self.submaps: list[Submap] = []
        self._current: _Growing | None = None
        self._previous: _Growing | None = None  # closed, still tested by the current's scans
        self._travelled = 0.0
        self._last_pose: np.ndarray | None = None
        self._earlier: deque[tuple[RangeImage, np.ndarray]] = deque(maxlen=EARLIER)

    def add(
        self, index: int, pose: np.ndarray, points: np.ndarray, intensity: np.ndarray | None
    ) -> None:
        if self._last_pose is not None:
            self._travelled += float(np.linalg.norm(pose[:3, 3] - self._last_pose[:3, 3]))
        self._last_pose = pose
        if self._current is None or self._travelled >= self.config.distance:
            self._close()
            voxels = VoxelSet(self.config.voxel_size)
            self._current, self._travelled = _Growing(index, np.linalg.inv(pose), voxels), 0.0
        current = self._current
        relative = current.anchor_inv @ pose
        keep = first_in_voxel(points, self.config.voxel_size)  # thin first, then move fewer
        local = points[keep] @ relative[:3, :3].T + relative[:3, 3]
        start = current.add(local, None if intensity is None else intensity[keep], index)
        current.last = index
        if not self.config.remove_moving:
            return
        for image, earlier_pose in self._earlier:  # what the scans before saw of the new voxels
            current.observe(image, earlier_pose, start)
        if len(points) and index % TEST_EVERY == 0:
            image = RangeImage(points)
            for growing in (self._previous, current):
                if growing is not None:
                    growing.observe(image, pose)
            self._earlier.append((image, pose))

    def _close(self) -> None:
        """The previous submap is final; the current one becomes the previous."""
        if self._previous is not None:
            closed = self._previous.closed(self.config.remove_moving)
            self.submaps.append(closed if self.keep is None else self.keep(closed))
        self._previous, self._current = self._current, None

    def finish(self) -> list[Submap]:
        self._close()
        self._close()
        return self.submaps
