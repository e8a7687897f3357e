"""Panels, poles and rails among a tile's points above the ground.

A panel is a patch of sheet points tilted like a panel: a sheet point's neighbours within
`radius` spread less than `flatness` off their plane and more than `breadth` along it (grass is
a volume of points, not a sheet; the ground and the grass tops are level). Sheet points linked
within `link` form a patch; a patch of at least `min_patch_points` is a panel. Every point
within `grow_distance` of its plane belongs to it, across the slope as far as the patch reaches
(plus `margin`: the edges, whose neighbourhoods hold half a sheet) and along the row as far as
such points cover the panel's breadth without a gap over `max_gap` or a dip in their number
(the steel between two tables; where the map holds too few points on the panel for a sheet,
far from the sensor's path, the panel goes on all the same; grass reaching the plane between
two tables covers its low edge only). Glass returns little light, grass several times more:
where the tile's intensity parts the sheets from the grass (`intensity_cue`), the panel holds
only the points darker than that split, so grass meeting a panel's edge stays grass; elsewhere
it leaves out the points whose neighbours fill a volume.

A pole is a thin vertical column standing alone. By geometry, it rises `min_column_span` above
the tallest points in the ring around it (a fence, a wall or a grass tuft fills the ring as
high as itself), densely; its points reach down into the grass. Poles are galvanised steel,
which returns more light than grass: where the tile's standing columns are brighter than its
other points (`intensity_cue`), poles are the columns of bright points, found within the grass
as above it, with few bright points in the ring (a bright fence has many). Under a panel the
rails are as bright but run level along the rows, so a column counts only its points below the
rail band there; the pole's points then reach up to the panel, and the other bright points of
the rail band are the rails. Poles are found where no panel is seen too: the outer rows'
panels face away from a sensor in the corridors, their poles do not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from slam.export.intensity_cue import relative_to_grass, split_from_grass


@dataclass(frozen=True)
class StructureConfig:
    min_height: float = 0.3  # m above the ground: lower points are no panel
    radius: float = 0.2  # m, the neighbourhood a point's flatness is judged over
    min_neighbours: int = 6
    flatness: float = 0.03  # m, the neighbours' spread off their plane at most
    volume: float = 0.06  # m, their spread off it at least where they fill a volume (grass)
    grass_spread: float = 0.05  # m, at least off their plane: grass, even a mown layer (the
    # intensity's reference; a panel's points over a rail spread less)
    breadth: float = 0.05  # m, their spread along the plane's narrower axis at least
    tilt: tuple[float, float] = (10.0, 50.0)  # deg from level, a panel plane's
    link: float = 0.25  # m between sheet points of one patch
    min_patch_points: int = 50  # sheet points of a panel patch at least
    grow_distance: float = 0.04  # m off the patch's plane: still the panel
    margin: float = 0.2  # m beyond the patch across the slope
    slice: float = 0.2  # m, the slices along the row a panel's run is judged in
    max_gap: float = 0.4  # m along the row without the panel's breadth covered: its end
    dip_share: float = 0.25  # a slice holding less of the most of the slices near it: a gap
    dip_reach: int = 5  # slices each side that are near
    grass_cell: float = 2.0  # m, the grid the grass's intensity level is taken over
    footprint_cell: float = 0.2  # m, the grid of a patch's footprint and of the panels' underside
    pole_floor: float = 0.1  # m above the ground where a pole's points start
    rail_band: float = 0.15  # m under the panel's underside: rails, not counted in a column
    column_cell: float = 0.1  # m, the grid the bright points are gathered in
    min_column_points: int = 3  # bright points below the rail band in a pole's column
    min_column_span: float = 0.3  # m of height they cover
    max_column_width: float = 0.05  # m, their horizontal spread (RMS) at most
    max_column_gap: float = 0.2  # m up a standing column without a point at most
    pole_radius: float = 0.08  # m from the column's axis: its points
    ring: tuple[float, float] = (0.15, 0.4)  # m from the axis: the ring around a pole
    max_ring_share: float = 0.5  # bright points in it over the height of the column, per own


def _local_shape(points: np.ndarray, c: StructureConfig) -> tuple[np.ndarray, ...]:
    """Per point: neighbour count, the square roots of the neighbourhood covariance's two
    smaller eigenvalues, and the tilt (deg) of its normal from vertical."""
    n = len(points)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0)
    pairs = cKDTree(points).query_pairs(c.radius, output_type="ndarray")
    everyone = np.arange(n)
    owner = np.r_[pairs[:, 0], pairs[:, 1], everyone]  # each pair both ways, and each point
    other = np.r_[pairs[:, 1], pairs[:, 0], everyone]
    counts = np.bincount(owner, minlength=n)
    d = points[other] - points[owner]
    mean = np.stack([np.bincount(owner, d[:, k], n) for k in range(3)], axis=1) / counts[:, None]
    cov = np.empty((n, 3, 3))
    for k in range(3):
        for m in range(k, 3):
            cov[:, k, m] = np.bincount(owner, d[:, k] * d[:, m], n) / counts
            cov[:, k, m] -= mean[:, k] * mean[:, m]
            cov[:, m, k] = cov[:, k, m]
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


@dataclass
class _Shapes:
    """Indices of a tile's points by the shape of their neighbourhoods."""

    sheet: np.ndarray  # flat and tilted like a panel
    grass: np.ndarray  # spread `grass_spread` off their plane at least
    volume: np.ndarray  # filling a volume: grass


def _shapes(points: np.ndarray, among: np.ndarray, c: StructureConfig) -> _Shapes:
    """The indices `among` by the shape their neighbours (among them) form."""
    counts, thin, broad, tilt = _local_shape(points[among], c)
    enough = counts >= c.min_neighbours
    sheet = enough & (thin < c.flatness) & (broad > c.breadth)
    sheet &= (tilt >= c.tilt[0]) & (tilt <= c.tilt[1])
    return _Shapes(
        among[sheet], among[enough & (thin >= c.grass_spread)], among[enough & (thin >= c.volume)]
    )


def _panel_mask(
    points: np.ndarray,
    high: np.ndarray,
    shapes: _Shapes,
    intensity: np.ndarray | None,
    c: StructureConfig,
) -> np.ndarray:
    """Mask of the points on a panel among the points `high` above the ground, from the
    `shapes` of their neighbourhoods. Where their `intensity` shows the sheets darker than the
    grass, a panel holds only points darker than the split between them (`intensity_cue`)."""
    seeds = shapes.sheet[np.isin(shapes.sheet, high)]
    if intensity is not None:
        dark = split_from_grass(intensity[shapes.grass], intensity[seeds], darker=True)
        if dark is not None:
            high = high[intensity[high] < dark]
            return _grown_panels(points, high, _shapes(points, high, c).sheet, c)
    return _grown_panels(points, np.setdiff1d(high, shapes.volume, assume_unique=True), seeds, c)


def _grown_panels(
    points: np.ndarray, high: np.ndarray, seeds: np.ndarray, c: StructureConfig
) -> np.ndarray:
    """Mask of the points `high` on the panels that the patches of sheet points `seeds` span."""
    mask = np.zeros(len(points), bool)
    if seeds.size < c.min_patch_points:
        return mask
    labels = _patches(points[seeds], c.link)
    sizes = np.bincount(labels)
    for k in np.flatnonzero(sizes >= c.min_patch_points):
        patch = points[seeds[labels == k]]
        centroid = patch.mean(axis=0)
        normal = np.linalg.svd(patch - centroid, full_matrices=False)[2][2]
        normal = normal if normal[2] > 0 else -normal
        patch_tilt = np.degrees(np.arccos(min(normal[2], 1.0)))
        if not c.tilt[0] <= patch_tilt <= c.tilt[1]:
            continue
        across = np.r_[normal[:2], 0.0] / np.linalg.norm(normal[:2])  # level, down the slope
        along = np.array([-across[1], across[0], 0.0])
        on_plane = high[np.abs((points[high] - centroid) @ normal) <= c.grow_distance]
        v = (points[on_plane] - centroid) @ across
        v_patch = (patch - centroid) @ across
        on_plane = on_plane[(v >= v_patch.min() - c.margin) & (v <= v_patch.max() + c.margin)]
        v = (points[on_plane] - centroid) @ across
        u = (points[on_plane] - centroid) @ along
        core = (patch - centroid) @ along
        mask[on_plane[_row_run(u, v, core, float(np.ptp(v_patch)), c)]] = True
    return mask


def _row_run(
    u: np.ndarray, v: np.ndarray, core: np.ndarray, breadth: float, c: StructureConfig
) -> np.ndarray:
    """Mask of the points (`u` along the row, `v` across the slope) in the run of `slice`-wide
    slices along the row that spans the `core` u values: a slice counts where its points
    cover half the patch's `breadth` (grass reaching the plane's extension between two tables
    covers its low edge only); runs bridge up to `max_gap` of slices that do not."""
    if u.size == 0:
        return np.zeros(0, bool)
    lo = min(u.min(), core.min())
    bins = np.floor((u - lo) / c.slice).astype(np.int64)
    n = int(bins.max()) + 1
    top = np.full(n, -np.inf)
    bottom = np.full(n, np.inf)
    np.maximum.at(top, bins, v)
    np.minimum.at(bottom, bins, v)
    held = np.bincount(bins, minlength=n)
    nearby = ndimage.maximum_filter1d(held, size=2 * c.dip_reach + 1, mode="constant")
    covered = np.flatnonzero((top - bottom >= 0.5 * breadth) & (held >= c.dip_share * nearby))
    if covered.size == 0:
        return np.zeros(u.size, bool)
    breaks = np.flatnonzero(np.diff(covered) * c.slice > c.max_gap + 1e-9)
    starts, ends = covered[np.r_[0, breaks + 1]], covered[np.r_[breaks, covered.size - 1]]
    first = np.floor((core.min() - lo) / c.slice)
    last = np.floor((core.max() - lo) / c.slice)
    spans = (ends >= first) & (starts <= last)
    if not spans.any():
        return np.zeros(u.size, bool)
    return (bins >= starts[spans].min()) & (bins <= ends[spans].max())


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


@dataclass
class Structure:
    """Per point of a tile: on a panel, a pole, a rail."""

    panel: np.ndarray
    pole: np.ndarray
    rail: np.ndarray


def find_structure(
    points: np.ndarray, height: np.ndarray, intensity: np.ndarray | None, c: StructureConfig
) -> Structure:
    """Panels, poles and rails among the points (N, 3) `height` above the ground, with their
    `intensity` where known. Poles come from the bright columns where the columns standing
    alone are brighter than the points around them (`intensity_cue`), else from those
    standing columns alone; rails need that brightness. Intensity is judged relative to the
    grass near each point (`intensity_cue.relative_to_grass`)."""
    shapes = _shapes(points, np.flatnonzero(height > c.pole_floor), c)
    if intensity is not None:
        intensity = relative_to_grass(points[:, :2], intensity, shapes.grass, c.grass_cell)
    panel = _panel_mask(points, np.flatnonzero(height > c.min_height), shapes, intensity, c)
    top = _underside(points, panel, c) if panel.any() else np.full(len(points), -np.inf)
    covered = np.isfinite(top)
    eligible = ~panel & (height > c.pole_floor) & (~covered | (points[:, 2] < top))
    counted = eligible & (~covered | (points[:, 2] < top - c.rail_band))
    pole, standing = _standing_columns(points, counted, eligible, c)
    none = np.zeros(len(points), bool)
    if intensity is None:
        return Structure(panel, pole, none)
    bright = split_from_grass(intensity[counted & ~pole], intensity[standing], darker=False)
    if bright is None:
        return Structure(panel, pole, none)
    lit = intensity >= bright
    pole = _bright_columns(points, counted & lit, eligible & lit, c)
    return Structure(panel, pole, eligible & ~counted & lit & ~pole)


def _thin_column(points: np.ndarray, own: np.ndarray, axis: np.ndarray, c: StructureConfig) -> bool:
    """Whether the points `own` around `axis` form a column: enough of them, over
    `min_column_span` of height, within `max_column_width` (RMS) of the axis."""
    if own.size < c.min_column_points or np.ptp(points[own, 2]) < c.min_column_span:
        return False
    spread = np.sqrt(np.mean(np.sum((points[own, :2] - axis) ** 2, axis=1)))
    return bool(spread <= c.max_column_width)


def _ring_footprint(c: StructureConfig) -> np.ndarray:
    """The cells of the `column_cell` grid within the `ring` around a cell's centre."""
    reach = int(np.ceil(c.ring[1] / c.column_cell))
    i, j = np.mgrid[-reach : reach + 1, -reach : reach + 1] * c.column_cell
    distance = np.hypot(i, j)
    return (distance >= c.ring[0]) & (distance <= c.ring[1])


def _standing_columns(
    points: np.ndarray, counted: np.ndarray, eligible: np.ndarray, c: StructureConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the pole points of the columns that stand alone by geometry, and of their
    standing parts: a pole rises `min_column_span` above the ring around it (a fence, a wall or
    grass fills the ring to its own top), thin, among the `counted` points (those below the
    rail band); its points are the `eligible` ones near its axis, down into the grass."""
    pole = np.zeros(len(points), bool)
    standing = np.zeros(len(points), bool)
    idx = np.flatnonzero(counted)
    if idx.size < c.min_column_points:
        return pole, standing
    xy = points[idx, :2]
    origin = xy.min(axis=0)
    ij = np.floor((xy - origin) / c.column_cell).astype(np.int64)
    empty = points[idx, 2].min() - 1.0  # a cell without points: lower than any
    top = np.full(tuple(ij.max(axis=0) + 1), empty)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), points[idx, 2])
    ring_top = ndimage.percentile_filter(
        top, 90, footprint=_ring_footprint(c), mode="constant", cval=empty
    )
    rises = (top - ring_top >= c.min_column_span) & (top == ndimage.maximum_filter(top, size=3))
    near_counted = cKDTree(xy)
    near_eligible = cKDTree(points[eligible, :2])
    eligible_idx = np.flatnonzero(eligible)
    for cell in np.argwhere(rises):
        floor = ring_top[cell[0], cell[1]]
        centre = origin + (cell + 0.5) * c.column_cell
        block = idx[near_counted.query_ball_point(centre, 1.5 * c.column_cell)]
        block = block[points[block, 2] > floor]
        if block.size == 0:
            continue
        axis = np.median(points[block, :2], axis=0)
        around = idx[near_counted.query_ball_point(axis, c.ring[1])]
        radial = np.linalg.norm(points[around, :2] - axis, axis=1)
        ring = around[radial > c.ring[0]]
        floor = np.percentile(points[ring, 2], 98) if ring.size else -np.inf
        own = around[(radial < c.pole_radius) & (points[around, 2] > floor)]
        if not _thin_column(points, own, axis, c):
            continue
        if np.diff(np.sort(points[own, 2])).max() > c.max_column_gap:
            continue  # the tallest blades of a tuft, not a post
        standing[own] = True
        pole[eligible_idx[near_eligible.query_ball_point(axis, c.pole_radius)]] = True
    return pole, standing


def _bright_columns(
    points: np.ndarray, counted: np.ndarray, bright: np.ndarray, c: StructureConfig
) -> np.ndarray:
    """Mask of the pole points among the `bright` ones: columns of bright points standing
    alone, within the grass as above it, judged on the `counted` ones (below the rail band)."""
    mask = np.zeros(len(points), bool)
    counted = np.flatnonzero(counted)
    bright = np.flatnonzero(bright)
    if counted.size < c.min_column_points:
        return mask
    xy = points[counted, :2]
    ij = np.floor((xy - xy.min(axis=0)) / c.column_cell).astype(np.int64)
    count = np.zeros(tuple(ij.max(axis=0) + 1))
    np.add.at(count, (ij[:, 0], ij[:, 1]), 1.0)
    peak = (count >= c.min_column_points) & (count == ndimage.maximum_filter(count, size=3))
    near_counted = cKDTree(xy)
    near_bright = cKDTree(points[bright, :2])
    for cell in np.argwhere(peak):
        centre = xy.min(axis=0) + (cell + 0.5) * c.column_cell
        block = counted[near_counted.query_ball_point(centre, 1.5 * c.column_cell)]
        axis = np.median(points[block, :2], axis=0)
        around = counted[near_counted.query_ball_point(axis, c.ring[1])]
        radial = np.linalg.norm(points[around, :2] - axis, axis=1)
        own = around[radial < c.pole_radius]
        if not _thin_column(points, own, axis, c):
            continue
        z = points[own, 2]
        ring = radial > c.ring[0]
        ring &= (points[around, 2] >= z.min()) & (points[around, 2] <= z.max())
        if ring.sum() > c.max_ring_share * own.size:
            continue  # a bright wall or fence, not a post standing alone
        mask[bright[near_bright.query_ball_point(axis, c.pole_radius)]] = True
    return mask
