"""The level square tiles a whole drive's map is processed in, each with a margin of its
neighbours' points, so that the work on one holds a bounded number of points."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tiling:
    """Tile (i, j) covers [i size, (i + 1) size) x [j size, (j + 1) size) in x and y."""

    size: float
    margin: float

    def keys(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) int64 tile index of each point."""
        return np.floor(np.asarray(xy)[:, :2] / self.size).astype(np.int64)

    def box(self, key: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """The tile's own lower and upper (x, y) corners."""
        lower = np.array(key, dtype=np.float64) * self.size
        return lower, lower + self.size

    def neighbours(self, key: tuple[int, int]) -> Iterator[tuple[int, int]]:
        """The tile and the tiles whose points may lie in its margin."""
        reach = int(np.ceil(self.margin / self.size))
        for di in range(-reach, reach + 1):
            for dj in range(-reach, reach + 1):
                yield key[0] + di, key[1] + dj

    def in_margin(self, points: np.ndarray, key: tuple[int, int]) -> np.ndarray:
        """Mask of the `points` inside the tile grown by its margin."""
        lower, upper = self.box(key)
        xy = np.asarray(points)[:, :2]
        return np.all((xy >= lower - self.margin) & (xy < upper + self.margin), axis=1)


def tile_runs(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """The points sorted by tile, stably (as `np.lexsort` on the keys would), from their (N, 2)
    tile keys (as `Tiling.keys` gives them): the order, where each tile's run starts (and the
    end), and the tiles. Each key is flattened to one integer: sorting rows is slow."""
    if len(keys) == 0:
        return np.zeros(0, np.int64), np.zeros(1, np.int64), []
    lower = keys.min(axis=0)
    span = int(keys[:, 1].max() - lower[1]) + 1
    flat = (keys[:, 0] - lower[0]) * span + (keys[:, 1] - lower[1])
    order = np.argsort(flat, kind="stable")
    flat = flat[order]
    starts = np.r_[0, np.flatnonzero(np.diff(flat)) + 1, len(flat)]
    first = flat[starts[:-1]]
    i, j = first // span + lower[0], first % span + lower[1]
    return order, starts, list(zip(i.tolist(), j.tolist(), strict=True))


def group_by_tile(keys: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """Indices of the points of each tile (keys as `Tiling.keys` gives them)."""
    if len(keys) == 0:
        return {}
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(unique) + 1))
    return {(int(k[0]), int(k[1])): order[bounds[n] : bounds[n + 1]] for n, k in enumerate(unique)}
