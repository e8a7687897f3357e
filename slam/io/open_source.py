"""Choose the reader from the path: a bag (ROS1, ROS2 sqlite3, MCAP) or a KITTI folder."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.bag_source import BagSource
from slam.io.kitti import KittiSource, find_kitti_root
from slam.io.source import Source


def open_source(paths: Sequence[Path | str], config: InputConfig | None = None) -> Source:
    """A source for what the user named; use it as a context manager."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise SlamError("no input given")
    for p in paths:
        if not p.exists():
            raise SlamError(f"{p}: no such file or directory")
    if len(paths) == 1 and paths[0].is_dir() and not (paths[0] / "metadata.yaml").exists():
        if find_kitti_root(paths[0]) is not None:
            return KittiSource(paths[0], config)
        if not any(paths[0].glob("*.db3")) and not any(paths[0].glob("*.mcap")):
            raise SlamError(f"{paths[0]}: neither a ROS2 bag folder nor a KITTI drive or sequence")
    return BagSource(paths, config)
