"""Panels and poles among a tile's points above the ground.

A panel is a patch of sheet points tilted like a panel: a sheet point's neighbours within
`radius` spread less than `flatness` off their plane and more than `breadth` along it (grass is
a volume of points, not a sheet; the ground and the grass tops are level). Sheet points linked
within `link` form a patch; a patch of at least `min_patch_points` is a panel, and every point
within `grow_distance` of its plane over its footprint belongs to it (the edges, whose
neighbourhoods hold half a sheet, and points beside the grass).

A pole is a vertical column of bright points under a panel: poles are galvanised steel, which
returns several times the light grass does, so within the grass as above it their points stand
out by intensity. The rails under the panels are as bright but run level along the rows, so a
column counts only its points below the rail band; the pole's points are then the bright points
around its axis up to the panel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class StructureConfig:
    min_height: float = 0.3  # m above the ground: lower points are no panel
    radius: float = 0.2  # m, the neighbourhood a point's flatness is judged over
    min_neighbours: int = 6
    flatness: float = 0.03  # m, the neighbours' spread off their plane at most
    breadth: float = 0.05  # m, their spread along the plane's narrower axis at least
    tilt: tuple[float, float] = (10.0, 50.0)  # deg from level, a panel plane's
    link: float = 0.25  # m between sheet points of one patch
    min_patch_points: int = 50  # sheet points of a panel patch at least
    grow_distance: float = 0.04  # m off the patch's plane: still the panel
    footprint_cell: float = 0.2  # m, the grid of a patch's footprint and of the panels' underside
    bright: float = 100.0  # intensity a pole's points reach (grass stays below)
    pole_floor: float = 0.1  # m above the ground where a pole's points start
    rail_band: float = 0.15  # m under the panel's underside: rails, not counted in a column
    column_cell: float = 0.1  # m, the grid the bright points are gathered in
    min_column_points: int = 3  # bright points below the rail band in a pole's column
    min_column_span: float = 0.3  # m of height they cover
    max_column_width: float = 0.1  # m, their horizontal spread (RMS) at most
    pole_radius: float = 0.08  # m from the column's axis: its points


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


def _patches(points: np.ndarray, link: float) -> np.ndarray:
    """Patch label per point: points linked by chains of steps shorter than `link`."""
    pairs = cKDTree(points).query_pairs(link, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def _cell_keys(xy: np.ndarray, cell: float) -> np.ndarray:
    ij = np.floor(xy / cell).astype(np.int64)
    return ij[:, 0] * 1_000_003 + ij[:, 1]


def _footprint(xy: np.ndarray, cell: float) -> np.ndarray:
    """Keys of the `cell` cells under `xy` and of their eight neighbours."""
    ij = np.unique(np.floor(xy / cell).astype(np.int64), axis=0)
    steps = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
    around = (ij[:, None, :] + steps[None]).reshape(-1, 2)
    return np.unique(around[:, 0] * 1_000_003 + around[:, 1])


def panel_mask(points: np.ndarray, height: np.ndarray, c: StructureConfig) -> np.ndarray:
    """Mask of the points (N, 3) `height` above the ground that lie on a panel."""
    mask = np.zeros(len(points), bool)
    high = np.flatnonzero(height > c.min_height)
    counts, thin, broad, tilt = _local_shape(points[high], c)
    sheet = (counts >= c.min_neighbours) & (thin < c.flatness) & (broad > c.breadth)
    seeds = high[sheet & (tilt >= c.tilt[0]) & (tilt <= c.tilt[1])]
    if seeds.size < c.min_patch_points:
        return mask
    labels = _patches(points[seeds], c.link)
    sizes = np.bincount(labels)
    cells = _cell_keys(points[high, :2], c.footprint_cell)
    for k in np.flatnonzero(sizes >= c.min_patch_points):
        patch = points[seeds[labels == k]]
        centroid = patch.mean(axis=0)
        normal = np.linalg.svd(patch - centroid, full_matrices=False)[2][2]
        patch_tilt = np.degrees(np.arccos(min(abs(normal[2]), 1.0)))
        if not c.tilt[0] <= patch_tilt <= c.tilt[1]:
            continue
        on_plane = np.abs((points[high] - centroid) @ normal) <= c.grow_distance
        over = np.isin(cells, _footprint(patch[:, :2], c.footprint_cell))
        mask[high[on_plane & over]] = True
    return mask


def _underside(points: np.ndarray, panel: np.ndarray, c: StructureConfig) -> np.ndarray:
    """Per point: the height of the lowest panel point in its footprint cell (in a cell
    without one, of the eight around it; -inf where no panel is over it)."""
    origin = points[:, :2].min(axis=0)
    fp = np.floor((points[:, :2] - origin) / c.footprint_cell).astype(np.int64)
    grid = np.full(tuple(fp.max(axis=0) + 1), np.inf)
    np.minimum.at(grid, (fp[panel, 0], fp[panel, 1]), points[panel, 2])
    around = ndimage.minimum_filter(grid, size=3, mode="constant", cval=np.inf)
    grid = np.where(np.isfinite(grid), grid, around)
    grid[~np.isfinite(grid)] = -np.inf
    return grid[fp[:, 0], fp[:, 1]]


def pole_mask(
    points: np.ndarray,
    height: np.ndarray,
    panel: np.ndarray,
    intensity: np.ndarray | None,
    c: StructureConfig,
) -> np.ndarray:
    """Mask of the points (N, 3) of the poles under the `panel` points; none without the
    points' `intensity`."""
    mask = np.zeros(len(points), bool)
    if intensity is None or not panel.any():
        return mask
    top = _underside(points, panel, c)
    bright = np.flatnonzero(
        ~panel & (intensity >= c.bright) & (height > c.pole_floor) & (points[:, 2] < top)
    )
    below_rails = bright[points[bright, 2] < top[bright] - c.rail_band]
    if below_rails.size < c.min_column_points:
        return mask
    ij = np.floor(points[below_rails, :2] / c.column_cell).astype(np.int64)
    ij -= ij.min(axis=0)
    occupied = np.zeros(tuple(ij.max(axis=0) + 1), bool)
    occupied[ij[:, 0], ij[:, 1]] = True
    cells, _ = ndimage.label(occupied, structure=np.ones((3, 3), bool))
    column = cells[ij[:, 0], ij[:, 1]] - 1
    tree = cKDTree(points[bright, :2])
    for k in range(column.max() + 1):
        own = points[below_rails[column == k]]
        if len(own) < c.min_column_points or np.ptp(own[:, 2]) < c.min_column_span:
            continue
        axis = np.median(own[:, :2], axis=0)
        if np.sqrt(np.mean(np.sum((own[:, :2] - axis) ** 2, axis=1))) > c.max_column_width:
            continue
        mask[bright[tree.query_ball_point(axis, c.pole_radius)]] = True
    return mask
