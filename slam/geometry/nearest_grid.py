"""Nearest neighbours within a bound, on a grid of cubic cells: the same answers as a k-d tree's
bounded query (`cKDTree.query(x, distance_upper_bound=d)`), found by scanning the cells around
each query point in shells of growing reach, and stopping once the next shell lies farther than
the nearest point found. ICP asks for the same target again and again with a bound of a few
cells, where this scans a few dozen points per query and a tree descends from its root."""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_CELLS = 1 << 24  # a target spread wider than this many cells keeps to its k-d tree


@njit(cache=True, nogil=True)
def _query(
    queries: np.ndarray,
    points: np.ndarray,
    order: np.ndarray,
    starts: np.ndarray,
    origin: np.ndarray,
    cell: float,
    dims: np.ndarray,
    bound: float,
) -> tuple[np.ndarray, np.ndarray]:
    n = queries.shape[0]
    distance = np.full(n, np.inf)
    nearest = np.full(n, order.shape[0], np.int64)
    reach = int(np.ceil(bound / cell))
    for k in range(n):
        best, found = bound * bound, -1
        inside = (queries[k] - origin) / cell
        home = np.floor(inside)
        cx, cy, cz = int(home[0]), int(home[1]), int(home[2])
        wall = cell * min(np.min(inside - home), np.min(home + 1 - inside))  # to the home's faces
        for r in range(reach + 1):
            if r > 0 and (wall + (r - 1) * cell) ** 2 >= best:
                break  # every point of this shell lies farther than the nearest found
            for dx in range(-r, r + 1):
                x = cx + dx
                if x < 0 or x >= dims[0]:
                    continue
                for dy in range(-r, r + 1):
                    y = cy + dy
                    if y < 0 or y >= dims[1]:
                        continue
                    for dz in range(-r, r + 1):
                        if max(abs(dx), abs(dy), abs(dz)) != r:
                            continue
                        z = cz + dz
                        if z < 0 or z >= dims[2]:
                            continue
                        c = (x * dims[1] + y) * dims[2] + z
                        for m in range(starts[c], starts[c + 1]):
                            d0 = points[m, 0] - queries[k, 0]
                            d1 = points[m, 1] - queries[k, 1]
                            d2 = points[m, 2] - queries[k, 2]
                            squared = d0 * d0 + d1 * d1 + d2 * d2
                            if squared < best:
                                best, found = squared, m
        if found >= 0:
            distance[k] = np.sqrt(best)
            nearest[k] = order[found]
    return distance, nearest


def _cells(points: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """The corner of the points' box and its cells along x, y and z."""
    if len(points) == 0:
        return np.zeros(3), np.ones(3, np.int64)
    origin = points.min(axis=0)
    return origin, np.floor((points.max(axis=0) - origin) / cell).astype(np.int64) + 1


class NearestGrid:
    """`points` sorted into cells of `cell` metres; `data` and `query` as a k-d tree has them."""

    def __init__(self, points: np.ndarray, cell: float) -> None:
        self.data = np.ascontiguousarray(points, dtype=np.float64)
        self.cell = float(cell)
        self.origin, self.dims = _cells(self.data, self.cell)
        index = np.floor((self.data - self.origin) / self.cell).astype(np.int64)
        linear = (index[:, 0] * self.dims[1] + index[:, 1]) * self.dims[2] + index[:, 2]
        self.order = np.argsort(linear, kind="stable")
        counts = np.bincount(linear, minlength=int(np.prod(self.dims)))
        self.starts = np.concatenate([[0], np.cumsum(counts)])
        self.sorted = self.data[self.order]

    @staticmethod
    def fits(points: np.ndarray, cell: float) -> bool:
        """Whether the points' box holds at most MAX_CELLS cells."""
        return float(np.prod(_cells(points, cell)[1].astype(np.float64))) <= MAX_CELLS

    def query(
        self, queries: np.ndarray, distance_upper_bound: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the nearest point closer than the bound and its index; inf and
        len(points) where none is."""
        return _query(
            np.ascontiguousarray(queries, dtype=np.float64),
            self.sorted,
            self.order,
            self.starts,
            self.origin,
            self.cell,
            self.dims,
            float(distance_upper_bound),
        )
