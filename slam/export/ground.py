"""The ground under the map: a grid of ground heights (a DTM in the map's local frame) that can
be evaluated anywhere, and how one tile of the map finds its ground.

API for other code (e.g. the as-built layout):

    model.at(x: np.ndarray, y: np.ndarray) -> np.ndarray
        ground height (m, local frame, z up) at each (x, y), bilinear between cell centres;
        NaN outside the grid
    model.height_above(points: np.ndarray) -> np.ndarray
        per point (N, 3) its z less the ground at its (x, y)

A tile's ground (`tile_ground`) uses the filters' own local ground (frontends' `local_ground`,
the lowest return around each point): the points within `band` of it are ground candidates, the
median candidate of each cell is the cell's height, and cells without candidates (under a panel
table, in dense grass) take their nearest measured neighbour's height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt, map_coordinates

from frontends.builtin.simple import GroundReferenceConfig, height_above_ground

UP = np.array([0.0, 0.0, 1.0])


@dataclass
class GroundModel:
    """Ground heights on a level grid: cell (i, j) has its centre at
    (x0 + (i + 0.5) cell, y0 + (j + 0.5) cell); NaN where no ground is known."""

    x0: float
    y0: float
    cell: float
    heights: np.ndarray  # (nx, ny) float64, m, local frame

    @classmethod
    def empty(cls, lower: np.ndarray, upper: np.ndarray, cell: float) -> GroundModel:
        """A grid over the box `lower`-`upper` (x, y), every height unknown."""
        x0, y0 = np.floor(np.asarray(lower[:2]) / cell) * cell
        shape = np.floor((np.asarray(upper[:2]) - (x0, y0)) / cell).astype(int) + 1
        return cls(float(x0), float(y0), cell, np.full(tuple(shape), np.nan))

    def _grid_coordinates(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                (np.asarray(x) - self.x0) / self.cell - 0.5,
                (np.asarray(y) - self.y0) / self.cell - 0.5,
            ]
        )

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at each (x, y); NaN outside the grid or next to unknown cells."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        ij = self._grid_coordinates(x.ravel(), y.ravel())
        # clamp to the outer cell centres, so the border half-cells are not lost
        shape = np.array(self.heights.shape)[:, None]
        inside = np.all((ij >= -0.5) & (ij <= shape - 0.5), axis=0)
        ij = np.clip(ij, 0, shape - 1)
        z = map_coordinates(self.heights, ij, order=1, mode="nearest", prefilter=False)
        z[~inside] = np.nan
        return z.reshape(x.shape)

    def height_above(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return points[:, 2] - self.at(points[:, 0], points[:, 1])

    def paste(self, other: GroundModel, lower: np.ndarray, upper: np.ndarray) -> None:
        """Take `other`'s heights (same cell, aligned grid) for the cells whose centres lie in
        the box `lower`-`upper`."""
        i = np.arange(self.heights.shape[0])
        j = np.arange(self.heights.shape[1])
        cx = self.x0 + (i + 0.5) * self.cell
        cy = self.y0 + (j + 0.5) * self.cell
        si = i[(cx >= lower[0]) & (cx < upper[0])]
        sj = j[(cy >= lower[1]) & (cy < upper[1])]
        if si.size == 0 or sj.size == 0:
            return
        oi = np.rint((self.x0 - other.x0) / self.cell).astype(int) + si
        oj = np.rint((self.y0 - other.y0) / self.cell).astype(int) + sj
        ok_i = (oi >= 0) & (oi < other.heights.shape[0])
        ok_j = (oj >= 0) & (oj < other.heights.shape[1])
        self.heights[np.ix_(si[ok_i], sj[ok_j])] = other.heights[np.ix_(oi[ok_i], oj[ok_j])]


def tile_ground(
    points: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    cell: float,
    band: float,
    seed_cell: float,
) -> GroundModel:
    """The ground of the points (N, 3) of one tile and its margin (box `lower`-`upper`), on a
    grid of `cell` aligned to multiples of it. Seeds are the points within `band` of the lowest
    return in their `seed_cell` (the filters' local ground); a cell's height is its median seed."""
    model = GroundModel.empty(lower, upper, cell)
    if len(points) == 0:
        return model
    reference = GroundReferenceConfig(reference="local", ground_cell=seed_cell, ground_window=0)
    seeds = points[height_above_ground(points, UP, reference) < band]
    ij = np.floor((seeds[:, :2] - (model.x0, model.y0)) / cell).astype(np.int64)
    shape = np.array(model.heights.shape)
    ok = np.all((ij >= 0) & (ij < shape), axis=1)
    ij, z = ij[ok], seeds[ok, 2]
    key = ij[:, 0] * shape[1] + ij[:, 1]
    order = np.lexsort((z, key))
    key, z = key[order], z[order]
    starts = np.flatnonzero(np.r_[True, np.diff(key) != 0])
    counts = np.diff(np.r_[starts, key.size])
    median = 0.5 * (z[starts + (counts - 1) // 2] + z[starts + counts // 2])
    flat = model.heights.ravel()
    flat[key[starts]] = median
    known = ~np.isnan(model.heights)
    if known.any() and not known.all():
        _, nearest = distance_transform_edt(~known, return_indices=True)
        model.heights = model.heights[nearest[0], nearest[1]]
    return model
