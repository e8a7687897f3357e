"""The map sorted by tile on disk: read once in chunks, each tile's points written to its own
slice of a temporary file, so that a tile and its margin can be read back without holding the
whole map."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from slam.export.tiles import Tiling

RECORD = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("time", "<f8")])


def records(
    points: np.ndarray, intensity: np.ndarray | None, time: np.ndarray | None
) -> np.ndarray:
    """A chunk as `RECORD`s (NaN where the map has no intensity or time)."""
    out = np.empty(len(points), RECORD)
    for d, name in enumerate("xyz"):
        out[name] = points[:, d]
    out["intensity"] = np.nan if intensity is None else intensity
    out["time"] = np.nan if time is None else time
    return out


def xyz(chunk: np.ndarray) -> np.ndarray:
    return np.column_stack([chunk[name].astype(np.float64) for name in "xyz"])


class TileStore:
    """Build with the count of points per tile, `add` every chunk once, then `read` tiles."""

    def __init__(self, path: Path, tiling: Tiling, counts: dict[tuple[int, int], int]) -> None:
        self.path, self.tiling = Path(path), tiling
        self.keys = sorted(counts)
        sizes = np.array([counts[k] for k in self.keys], np.int64)
        starts = np.r_[0, np.cumsum(sizes)]
        self.start = {k: int(starts[n]) for n, k in enumerate(self.keys)}
        self.size = {k: int(sizes[n]) for n, k in enumerate(self.keys)}
        self._filled = dict.fromkeys(self.keys, 0)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
        os.ftruncate(self._fd, int(starts[-1]) * RECORD.itemsize)

    def add(self, chunk: np.ndarray) -> None:
        """Write each point of the chunk (`RECORD`s) into its tile's slice."""
        keys = self.tiling.keys(xyz(chunk))
        order = np.lexsort((keys[:, 1], keys[:, 0]))
        chunk, keys = chunk[order], keys[order]
        change = np.flatnonzero(np.any(np.diff(keys, axis=0) != 0, axis=1)) + 1
        for a, b in zip(np.r_[0, change], np.r_[change, len(chunk)], strict=True):
            key = (int(keys[a, 0]), int(keys[a, 1]))
            at = self.start[key] + self._filled[key]
            os.pwrite(self._fd, chunk[a:b].tobytes(), at * RECORD.itemsize)
            self._filled[key] += int(b - a)

    def tile(self, key: tuple[int, int]) -> np.ndarray:
        """The points of one tile."""
        n = self.size.get(key, 0)
        if n == 0:
            return np.zeros(0, RECORD)
        data = os.pread(self._fd, n * RECORD.itemsize, self.start[key] * RECORD.itemsize)
        return np.frombuffer(data, RECORD)

    def with_margin(self, key: tuple[int, int]) -> tuple[np.ndarray, int]:
        """The tile's points first, then its neighbours' within the margin; and how many are
        the tile's own."""
        own = self.tile(key)
        around = [self.tile(k) for k in self.tiling.neighbours(key) if k != key]
        around = [a[self.tiling.in_margin(xyz(a), key)] for a in around if len(a)]
        return np.concatenate([own, *around]), len(own)

    def close(self) -> None:
        os.close(self._fd)
        self.path.unlink(missing_ok=True)
