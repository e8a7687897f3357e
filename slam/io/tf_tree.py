"""The tree of coordinate frames a bag's /tf_static (and /tf) describe, and the pose of one frame
in another through it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from slam.errors import SlamError


class TfChainError(SlamError):
    """Two frames that no chain of transforms joins."""


@dataclass(frozen=True)
class FrameTransform:
    """The pose of frame `child` in frame `parent` (a geometry_msgs/TransformStamped), and the
    topic it came from."""

    parent: str
    child: str
    rotation: tuple[float, float, float, float]  # x, y, z, w
    translation: tuple[float, float, float]
    topic: str = "/tf_static"

    def matrix(self) -> np.ndarray:
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_quat(self.rotation).as_matrix()
        pose[:3, 3] = self.translation
        return pose


def frame_name(frame_id: str) -> str:
    """A frame id as tf2 compares it: ROS1 drivers may write a leading slash."""
    return frame_id.strip().lstrip("/")


class TfTree:
    """Frames joined by transforms; a child's later transform replaces its earlier one."""

    def __init__(self, transforms: list[FrameTransform]) -> None:
        self.up: dict[str, FrameTransform] = {}
        for t in transforms:
            self.up[frame_name(t.child)] = t

    def __bool__(self) -> bool:
        return bool(self.up)

    def _to_root(self, frame: str) -> tuple[str, np.ndarray, set[str]]:
        """The root above `frame`, the pose of `frame` in it, and the topics of the links."""
        pose, topics, seen = np.eye(4), set(), {frame}
        while frame in self.up:
            link = self.up[frame]
            pose = link.matrix() @ pose
            topics.add(link.topic)
            frame = frame_name(link.parent)
            if frame in seen:
                raise TfChainError(f"the transforms form a loop through frame '{frame}'")
            seen.add(frame)
        return frame, pose, topics

    def pose(self, target: str, source: str) -> tuple[np.ndarray, set[str]]:
        """The pose (4x4) of frame `source` in frame `target` and the topics it was chained
        from; frames that no chain joins raise TfChainError, naming where each chain ends."""
        target, source = frame_name(target), frame_name(source)
        if target == source:
            return np.eye(4), set()
        root_t, pose_t, topics_t = self._to_root(target)
        root_s, pose_s, topics_s = self._to_root(source)
        if root_t != root_s:
            known = {*self.up, *(frame_name(t.parent) for t in self.up.values())}

            def where(frame: str, root: str) -> str:
                if frame not in known:
                    return f"'{frame}' is in none of them"
                return f"'{frame}' is under '{root}'" if root != frame else f"'{frame}' is a root"

            raise TfChainError(
                f"no chain of transforms from '{source}' to '{target}': {where(source, root_s)}, "
                f"{where(target, root_t)} (frames: {', '.join(sorted(known)) or 'none'})"
            )
        return np.linalg.inv(pose_t) @ pose_s, topics_t | topics_s
