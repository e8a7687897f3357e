"""The map sorted by tile on disk: each chunk is read once and its points appended to one
temporary file in runs of one tile, so that a tile and its margin can be read back without
holding the whole map.

A point near a tile's edge is appended a second time for each neighbour whose margin holds it,
so that a tile with its margin is read from its own runs alone, never from its neighbours'
whole tiles. Its runs come back in the order a read of the neighbours would give: the tile's
own points, then each neighbour's in `Tiling.neighbours` order, each in the order added."""

from __future__ import annotations

import os
from collections import defaultdict
from pathlib import Path

import numpy as np

from slam.export.tiles import Tiling, tile_runs

RECORD = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("time", "<f8")])
OWN = 0  # rank of a tile's own points among the runs it is read from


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
    """`add` every chunk once, then read `tile`s or tiles `with_margin`; `keys` are the tiles
    that hold points of their own, sorted."""

    def __init__(self, path: Path, tiling: Tiling) -> None:
        self.path, self.tiling = Path(path), tiling
        # tile -> (rank, offset in records, length) of each run it is read from
        self._runs: dict[tuple[int, int], list[tuple[int, int, int]]] = defaultdict(list)
        self._end = 0
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
        reach = [key for key in tiling.neighbours((0, 0)) if key != (0, 0)]
        # the rank of the tile at offset (di, dj) from a tile, among the neighbours it reads
        self._rank = {offset: OWN + 1 + n for n, offset in enumerate(reach)}

    @property
    def keys(self) -> list[tuple[int, int]]:
        return sorted(k for k, runs in self._runs.items() if any(r == OWN for r, _, _ in runs))

    def add(self, chunk: np.ndarray) -> None:
        """Append each point of the chunk (`RECORD`s) to its tile's runs, and to the runs of
        each neighbour whose margin holds it."""
        points = xyz(chunk)
        order, starts, keys = tile_runs(self.tiling.keys(points))
        chunk, points = chunk[order], points[order]
        for a, b, key in zip(starts[:-1], starts[1:], keys, strict=True):
            self._append(key, OWN, chunk[a:b])
            near = self._near_edge(points[a:b], key)
            if not near.any():
                continue
            edge, xy = chunk[a:b][near], points[a:b][near]
            for other in self.tiling.neighbours(key):
                if other == key:
                    continue
                inside = self.tiling.in_margin(xy, other)
                if inside.any():
                    offset = (key[0] - other[0], key[1] - other[1])
                    self._append(other, self._rank[offset], edge[inside])

    def _near_edge(self, points: np.ndarray, key: tuple[int, int]) -> np.ndarray:
        """The points that may lie in a neighbour's margin: within it (and a rounding's
        slack) of their own tile's edges."""
        lower, upper = self.tiling.box(key)
        reach = self.tiling.margin * (1 + 1e-6) + 1e-9 * self.tiling.size
        xy = points[:, :2]
        return np.any((xy < lower + reach) | (xy >= upper - reach), axis=1)

    def _append(self, key: tuple[int, int], rank: int, part: np.ndarray) -> None:
        os.pwrite(self._fd, part.tobytes(), self._end * RECORD.itemsize)
        self._runs[key].append((rank, self._end, len(part)))
        self._end += len(part)

    def _read(self, runs: list[tuple[int, int, int]]) -> np.ndarray:
        parts = [
            np.frombuffer(os.pread(self._fd, n * RECORD.itemsize, at * RECORD.itemsize), RECORD)
            for _, at, n in runs
        ]
        return np.concatenate(parts) if parts else np.zeros(0, RECORD)

    def tile(self, key: tuple[int, int]) -> np.ndarray:
        """The points of one tile."""
        return self._read([run for run in self._runs.get(key, []) if run[0] == OWN])

    def with_margin(self, key: tuple[int, int]) -> tuple[np.ndarray, int]:
        """The tile's points first, then its neighbours' within the margin; and how many are
        the tile's own."""
        runs = sorted(self._runs.get(key, []), key=lambda run: run[0])  # stable: added order
        own = sum(n for rank, _, n in runs if rank == OWN)
        return self._read(runs), own

    def close(self) -> None:
        os.close(self._fd)
        self.path.unlink(missing_ok=True)
