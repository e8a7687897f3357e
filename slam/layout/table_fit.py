"""Panel tables from the map's panel points: one connected patch per table (tables in a row are
split by their gaps, or by the expected table length where they touch), a robust plane through
it, and the rectangle its inliers fill in that plane."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.layout.clusters import grid_clusters
from slam.layout.features import GroundHeight, Table, table_from_corners
from slam.layout.plane_fit import fit_plane


@dataclass(frozen=True)
class TableFitOptions:
    cell: float = 0.25  # m, the grid that splits panel points into patches (a gap of twice
    # this always splits; far from the sensor's path a panel holds a point or so a cell)
    min_per_cell: int = 1  # points in a grid cell for it to join a patch
    plane_threshold: float = 0.06  # m from the plane: a panel point
    min_points: int = 150  # plane inliers: fewer is no table
    min_length: float = 1.0  # m along the table
    min_width: float = 0.4  # m up its slope
    min_coverage: float = 0.35  # share of the rectangle's 0.2 m cells holding a point
    max_gap_along: float = 0.5  # m: empty stretches inside a table (module gaps, shadows)
    max_gap_across: float = 0.3
    table_length: float | None = None  # m: a patch over 1.5 of it is that many tables touching


def _bulk(values: np.ndarray, max_gap: float, bin_size: float = 0.1) -> np.ndarray:
    """Mask of the run of occupied bins (empty stretches up to `max_gap` bridged) holding the
    most values: strays beyond a gap are left out."""
    lo = values.min()
    bins = np.floor((values - lo) / bin_size).astype(np.int64)
    counts = np.bincount(bins)
    occupied = np.flatnonzero(counts > 0)
    breaks = np.flatnonzero(np.diff(occupied) * bin_size > max_gap + 1e-9)
    starts = np.r_[occupied[0], occupied[breaks + 1]]
    ends = np.r_[occupied[breaks], occupied[-1]]
    held = [counts[a : b + 1].sum() for a, b in zip(starts, ends, strict=True)]
    k = int(np.argmax(held))
    return (bins >= starts[k]) & (bins <= ends[k])


def _edge(values: np.ndarray, strip: float = 0.2, ramp: float = 0.05) -> float:
    """Where a sharp edge lies below sorted `values` spread evenly from it: the points of the
    first `strip` past the third lowest value, at the density further in, put the edge that far
    back. Noise moves points both ways across it, so the edge is not pushed outwards as the
    lowest value is; a soft count (a `ramp` each side of the strip's end) keeps a lattice of
    points (a voxel map) from counting a whole line of them in or out."""
    first = values[min(2, values.size - 1)]
    end = first + strip
    window = min(1.0, (values[-1] - values[0]) / 3)
    inner = np.count_nonzero((values >= end + ramp) & (values < end + ramp + window))
    if inner == 0 or window <= 0:
        return float(values[0])
    held = np.clip((end + ramp - values) / (2 * ramp), 0.0, 1.0).sum()
    return float(end - held * window / inner)


def _extent(values: np.ndarray, max_gap: float) -> tuple[float, float]:
    """The span of the points' bulk along one axis, from edge to edge."""
    bulk = np.sort(values[_bulk(values, max_gap)])
    return _edge(bulk), -_edge(-bulk[::-1])


def _coverage(u: np.ndarray, v: np.ndarray, span_u: tuple, span_v: tuple, cell=0.2) -> float:
    nu = max(1, int(np.ceil((span_u[1] - span_u[0]) / cell)))
    nv = max(1, int(np.ceil((span_v[1] - span_v[0]) / cell)))
    inside = (u >= span_u[0]) & (u <= span_u[1]) & (v >= span_v[0]) & (v <= span_v[1])
    i = np.minimum(((u[inside] - span_u[0]) / cell).astype(np.int64), nu - 1)
    j = np.minimum(((v[inside] - span_v[0]) / cell).astype(np.int64), nv - 1)
    return float(np.unique(i * nv + j).size / (nu * nv))


def fit_table(
    points: np.ndarray,
    z_ground: GroundHeight,
    options: TableFitOptions,
    rng: np.random.Generator,
) -> list[Table]:
    """The table (or, where the patch is several touching tables, the tables) one patch of panel
    points holds; none where the support is too thin. Ids and rows are the caller's to give."""
    o = options
    plane = fit_plane(points, o.plane_threshold, rng=rng)
    if plane is None or plane.inliers.sum() < o.min_points:
        return []
    inl = points[plane.inliers]
    n = plane.normal
    xy = inl[:, :2] - inl[:, :2].mean(axis=0)
    along = np.linalg.eigh(xy.T @ xy)[1][:, 1]
    a = np.r_[along, -(n[0] * along[0] + n[1] * along[1]) / n[2]]
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    b = b if b[2] >= 0 else -b  # up the slope
    rel = inl - plane.centroid
    u, v = rel @ a, rel @ b
    span_u = _extent(u, o.max_gap_along)
    span_v = _extent(v, o.max_gap_across)
    length = span_u[1] - span_u[0]
    if o.table_length is not None and length > 1.5 * o.table_length:
        parts = int(round(length / o.table_length))
        cuts = span_u[0] + length * np.arange(parts + 1) / parts
        piece = np.digitize(u, cuts[1:-1])
        single = TableFitOptions(**{**o.__dict__, "table_length": None})
        return [t for k in range(parts) for t in fit_table(inl[piece == k], z_ground, single, rng)]
    if length < o.min_length or span_v[1] - span_v[0] < o.min_width:
        return []
    coverage = _coverage(u, v, span_u, span_v)
    if coverage < o.min_coverage:
        return []
    corners = np.array(
        [plane.centroid + su * a + sv * b for su, sv in
         ((span_u[0], span_v[0]), (span_u[1], span_v[0]), (span_u[1], span_v[1]),
          (span_u[0], span_v[1]))]
    )  # fmt: skip
    x, y = corners[:, 0], corners[:, 1]
    if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0:  # clockwise: run the other way
        corners = corners[[1, 0, 3, 2]]
    quality = {
        "points": int(plane.inliers.sum()),
        "inlier_share": round(float(plane.inliers.mean()), 3),
        "plane_rms": round(plane.rms, 4),
        "coverage": round(coverage, 3),
    }
    return [table_from_corners("", -1, corners, z_ground, quality)]


def fit_tables(
    points: np.ndarray,
    z_ground: GroundHeight,
    options: TableFitOptions | None = None,
    seed: int = 0,
) -> list[Table]:
    """Every table the panel points (N, 3) support, unnamed (see row_lines.name_tables)."""
    o = options or TableFitOptions()
    rng = np.random.default_rng(seed)
    labels = grid_clusters(points[:, :2], o.cell, o.min_per_cell)
    tables = []
    for k in range(int(labels.max()) + 1 if len(labels) else 0):
        patch = points[labels == k]
        if len(patch) >= o.min_points:
            tables += fit_table(patch, z_ground, o, rng)
    return tables
