"""Closed submaps kept on disk and read back at each use: over a long drive they are most of
what a run would otherwise hold, and the loop search and the map need only a few at a time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.graph.submaps import Submap


class SpilledSubmap(Submap):
    """A submap whose arrays live in one .npz file; `points`, `intensity` and `node` read it."""

    def __init__(self, submap: Submap, path: Path) -> None:
        arrays = {
            name: value
            for name, value in (
                ("points", submap.points),
                ("intensity", submap.intensity),
                ("node", submap.node),
            )
            if value is not None
        }
        np.savez(path, **arrays)
        self.anchor, self.last, self.path = submap.anchor, submap.last, Path(path)
        self._stored = frozenset(arrays)

    def move_to(self, folder: Path) -> None:
        """Read from `folder` from now on (the file was moved there with its folder)."""
        self.path = Path(folder) / self.path.name

    def _read(self, name: str) -> np.ndarray | None:
        if name not in self._stored:
            return None
        with np.load(self.path) as arrays:
            return arrays[name]

    @property
    def points(self) -> np.ndarray:  # type: ignore[override]
        return self._read("points")

    @property
    def intensity(self) -> np.ndarray | None:  # type: ignore[override]
        return self._read("intensity")

    @property
    def node(self) -> np.ndarray | None:  # type: ignore[override]
        return self._read("node")


def spill_submap(submap: Submap, folder: Path) -> SpilledSubmap:
    """`submap` written into `folder` (created if missing), named by its anchor."""
    folder.mkdir(parents=True, exist_ok=True)
    return SpilledSubmap(submap, folder / f"submap_{submap.anchor:08d}.npz")
