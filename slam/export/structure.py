"""Panels and poles among a tile's points above the ground.

A panel point sits in a flat patch of points (its neighbours within `radius` spread less than
`flatness` off their plane, more than `breadth` along it) tilted like a panel: grass is a
volume of points, not a sheet, and the ground and the grass tops are level.

A pole point stands under a panel in a column of points that rises well over the columns
around it (the shaded grass under a table) towards the panel; a rail under the panel rises as
high but holds a point or two, not a run of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class StructureConfig:
    min_height: float = 0.3  # m above the ground: lower points are no panel
    radius: float = 0.2  # m, the neighbourhood a point's flatness is judged over
    min_neighbours: int = 6
    flatness: float = 0.03  # m, the neighbours' spread off their plane at most
    breadth: float = 0.05  # m, their spread along the plane's narrower axis at least
    tilt: tuple[float, float] = (10.0, 50.0)  # deg from level, a panel plane's
    footprint_cell: float = 0.2  # m, the grid under the panels
    under_gap: float = 0.03  # m under the panel's lowest point: still under it
    column_cell: float = 0.1  # m, the grid of columns (the map's voxel)
    pole_floor: float = 0.15  # m above the ground where a pole's counted points start
    ring_percentile: float = 80.0  # of the tops of the columns around: the grass there
    clearance: float = 0.1  # m over that top: a pole's points
    min_column_points: int = 4  # over the columns around, in a pole's column
    min_column_span: float = 0.3  # m of height they cover
    pole_radius: float = 0.07  # m from the column's axis: its points


def _local_shape(points: np.ndarray, c: StructureConfig) -> tuple[np.ndarray, ...]:
    """Per point: neighbour count, the square roots of the neighbourhood covariance's two
    smaller eigenvalues, and the tilt (deg) of its normal from vertical."""
    n = len(points)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0)
    tree = cKDTree(points)
    lists = tree.query_ball_point(points, c.radius)
    counts = np.fromiter((len(x) for x in lists), np.int64, n)
    flat = np.fromiter((i for x in lists for i in x), np.int64, int(counts.sum()))
    owner = np.repeat(np.arange(n), counts)
    d = points[flat] - points[owner]
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    mean = np.add.reduceat(d, starts, axis=0) / counts[:, None]
    outer = np.add.reduceat(d[:, :, None] * d[:, None, :], starts, axis=0) / counts[:, None, None]
    cov = outer - mean[:, :, None] * mean[:, None, :]
    values, vectors = np.linalg.eigh(cov)
    values = np.sqrt(np.clip(values, 0.0, None))
    tilt = np.degrees(np.arccos(np.clip(np.abs(vectors[:, 2, 0]), 0.0, 1.0)))
    return counts, values[:, 0], values[:, 1], tilt


def panel_mask(points: np.ndarray, height: np.ndarray, c: StructureConfig) -> np.ndarray:
    """Mask of the points (N, 3) `height` above the ground that lie on a panel."""
    mask = np.zeros(len(points), bool)
    high = np.flatnonzero(height > c.min_height)
    counts, thin, broad, tilt = _local_shape(points[high], c)
    sheet = (counts >= c.min_neighbours) & (thin < c.flatness) & (broad > c.breadth)
    mask[high[sheet & (tilt >= c.tilt[0]) & (tilt <= c.tilt[1])]] = True
    return mask


def _cells(xy: np.ndarray, origin: np.ndarray, cell: float) -> np.ndarray:
    return np.floor((xy - origin) / cell).astype(np.int64)


def pole_mask(
    points: np.ndarray, height: np.ndarray, panel: np.ndarray, c: StructureConfig
) -> np.ndarray:
    """Mask of the points (N, 3) of pole columns under the `panel` points."""
    mask = np.zeros(len(points), bool)
    if not panel.any():
        return mask
    origin = points[:, :2].min(axis=0)
    # the lowest panel point over each footprint cell, spread one cell each way
    fp = _cells(points[:, :2], origin, c.footprint_cell)
    shape = tuple(fp.max(axis=0) + 1)
    underside = np.full(shape, np.inf)
    np.minimum.at(underside, (fp[panel, 0], fp[panel, 1]), points[panel, 2])
    # holes in the panel points closed; a column stands a cell inside the panels' outline
    covered = ndimage.binary_closing(np.isfinite(underside), np.ones((5, 5), bool))
    inside = ndimage.binary_erosion(covered, np.ones((3, 3), bool))
    underside = ndimage.minimum_filter(underside, size=5, mode="constant", cval=np.inf)
    underside[~inside] = -np.inf
    below = underside[fp[:, 0], fp[:, 1]] - c.under_gap
    under = np.flatnonzero(~panel & (points[:, 2] < below) & (height > c.pole_floor))
    if under.size == 0:
        return mask
    col = _cells(points[under, :2], origin, c.column_cell) + 2
    cshape = tuple(col.max(axis=0) + 3)
    cells = (col[:, 0], col[:, 1])
    top = np.zeros(cshape)
    np.maximum.at(top, cells, height[under])
    ring = np.ones((5, 5), bool)
    ring[1:4, 1:4] = False
    around = ndimage.percentile_filter(top, c.ring_percentile, footprint=ring, mode="constant")
    above = height[under] > around[cells] + c.clearance
    count = np.zeros(cshape)
    np.add.at(count, (col[above, 0], col[above, 1]), 1.0)
    low = np.full(cshape, np.inf)
    np.minimum.at(low, (col[above, 0], col[above, 1]), height[under][above])
    peak = count == ndimage.maximum_filter(count, size=3, mode="constant")
    pole = peak & (count >= c.min_column_points) & (top - low >= c.min_column_span)
    if not pole.any():
        return mask
    # the column's axis, and the points near it in and around its cell
    label = np.zeros(cshape, np.int64)
    label[pole] = np.arange(1, pole.sum() + 1)
    own = label[col[:, 0], col[:, 1]]
    axis = np.zeros((pole.sum() + 1, 2))
    for k in range(2):
        axis[1:, k] = ndimage.median(points[under, k], own, np.arange(1, pole.sum() + 1))
    near = ndimage.maximum_filter(label, size=3, mode="constant")[col[:, 0], col[:, 1]]
    close = (near > 0) & (np.linalg.norm(points[under, :2] - axis[near], axis=1) < c.pole_radius)
    mask[under[close]] = True
    return mask
