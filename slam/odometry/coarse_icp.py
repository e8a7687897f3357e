"""KISS-ICP's `register_frame` driven in two halves, match and keep, so that the odometry decides
which pose KISS-ICP goes on from before its local map and adaptive threshold take the scan in.

`register_frame` inserts the scan at its own pose and learns its threshold from it before it
returns: were the odometry to replace a slipped step by the prediction afterwards, the slipped
copy of the scan would stay in the map that registers the next scans, and the slip in the
threshold. Here a replaced step leaves both as if KISS-ICP had found the predicted pose, at no
cost to the others (no copy of the ~100k-point map).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP


@dataclass
class CoarseMatch:
    """One scan matched but not yet taken in: what `CoarseIcp.keep` needs to insert it."""

    frame: np.ndarray  # (N, 3) the scan as KISS-ICP's preprocessing left it
    downsampled: np.ndarray  # the points that go into the local map
    guess: np.ndarray  # 4x4, the pose matching started from
    pose: np.ndarray  # 4x4, the pose KISS-ICP found


class CoarseIcp:
    """KISS-ICP's own pieces (preprocessing, voxelization, threshold, registration, local map) in
    its own order, with the pose the scan is inserted at left to the caller."""

    def __init__(self, config: KISSConfig) -> None:
        self.kiss = KissICP(config)

    @property
    def pose(self) -> np.ndarray:
        """The pose of the last scan taken in (KISS-ICP's odometry frame)."""
        return self.kiss.last_pose

    @property
    def motion(self) -> np.ndarray:
        """KISS-ICP's constant-velocity guess: the last step it took."""
        return self.kiss.last_delta

    def match(self, points: np.ndarray, motion: np.ndarray) -> CoarseMatch:
        """Register `points` against the local map, starting from the last pose moved by
        `motion`; nothing is changed until `keep`."""
        kiss = self.kiss
        frame = kiss.preprocessor.preprocess(points, np.empty(0), motion)
        source, downsampled = kiss.voxelize(frame)
        sigma = kiss.adaptive_threshold.get_threshold()
        guess = kiss.last_pose @ motion
        pose = kiss.registration.align_points_to_map(
            points=source,
            voxel_map=kiss.local_map,
            initial_guess=guess,
            max_correspondance_distance=3 * sigma,
            kernel=sigma,
        )
        return CoarseMatch(frame, downsampled, guess, pose)

    def keep(self, match: CoarseMatch, pose: np.ndarray) -> None:
        """Take the matched scan in at `pose`: KISS-ICP's own, or the one put in its place."""
        kiss = self.kiss
        kiss.adaptive_threshold.update_model_deviation(np.linalg.inv(match.guess) @ pose)
        kiss.local_map.update(match.downsampled, pose)
        kiss.last_delta = np.linalg.inv(kiss.last_pose) @ pose
        kiss.last_pose = pose

    def carry(self, step: np.ndarray) -> None:
        """Move on by `step` with no scan to match (none in range), as the odometry's pose does:
        else the next match spans both intervals and is put on top of a pose already moved."""
        self.kiss.last_pose = self.kiss.last_pose @ step
