"""Keep the solar structure, drop the rest: every panel row in view by RANSAC under a tilt
constraint against gravity, then the poles as plumb lines no taller than the panels, found block
by block."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from frontends.base import Filter
from frontends.builtin.simple import GroundReferenceConfig, height_above_ground
from slam.io.records import Scan


class PanelPoleConfig(GroundReferenceConfig):
    reference: Literal["sensor", "local"] = Field(
        "local",
        description="which ground the heights are measured from: 'sensor', the plane "
        "mount_height under the sensor; 'local', the lowest return around each point",
    )
    height_gate: float = Field(
        1.0, description="m above ground: points that may seed a panel plane"
    )
    min_panel_height: float = Field(
        0.6, description="m above ground: the lowest a panel point may be"
    )
    tilt_min_deg: float = Field(
        10.0, ge=0, description="least panel tilt from level (gravity's, where the IMU gives it)"
    )
    tilt_max_deg: float = Field(40.0, le=80, description="largest panel tilt from level")
    panel_distance: float = Field(0.06, gt=0, description="m from the plane: panel points")
    min_panel_points: int = Field(
        150, ge=3, description="a plane with fewer inliers is no panel row"
    )
    max_rows: int = Field(8, ge=1, description="panel rows looked for per scan")
    iterations: int = Field(96, ge=1, description="RANSAC hypotheses per plane")
    sample_cell: float = Field(
        1.5, gt=0, description="m: a hypothesis' three points share a cube this large"
    )
    block: float = Field(1.0, gt=0, description="m, side of the blocks searched for poles")
    pole_radius: float = Field(
        0.06, gt=0, description="m from the axis: pole points (radius + noise)"
    )
    min_pole_points: int = Field(6, ge=2)
    min_pole_height: float = Field(
        0.0, ge=0, description="m above ground: lower points are not pole"
    )
    seed: int = 0

    @model_validator(mode="after")
    def _tilts(self) -> PanelPoleConfig:
        if self.tilt_max_deg <= self.tilt_min_deg:
            raise ValueError("tilt_max_deg must exceed tilt_min_deg")
        return self


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product (np.cross is slow on many short rows)."""
    return np.stack(
        [
            u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
            u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
            u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0],
        ],
        axis=1,
    )


def behind(signed: np.ndarray, offset: np.ndarray | float, width: float) -> np.ndarray:
    """Whether points lie `width` to `3 width` behind a plane as the sensor (at the origin) sees
    it: on the side away from the sensor, `offset` being the sensor's own signed distance."""
    away = -np.sign(offset) * signed
    return (away >= width) & (away < 3 * width)


def opaque_contrast(signed: np.ndarray, offset: np.ndarray, width: float) -> np.ndarray:
    """Per column of `signed` (distances of points to a plane), the points within `width` of it
    less those just behind it. A panel is opaque: nothing is seen behind it. A plane through
    vegetation, which the beams pierce, finds as many behind it as on it (a canopy's top too)."""
    inner = (np.abs(signed) < width).sum(axis=0)
    return inner - behind(signed, offset, width).sum(axis=0)


def local_triples(
    points: np.ndarray, n: int, cell: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`n` random triples of points, the second and third from the first's cube of `cell`
    metres. Rows seen from their ends each hold a few percent of the points: three points drawn
    anywhere rarely share a panel, three drawn close together often do."""
    ijk = np.floor(points / cell).astype(np.int64)
    ijk -= ijk.min(axis=0)
    key = (ijk[:, 0] * (ijk[:, 1].max() + 1) + ijk[:, 1]) * (ijk[:, 2].max() + 1) + ijk[:, 2]
    order = np.argsort(key)
    _, starts, counts = np.unique(key[order], return_index=True, return_counts=True)
    cell_of = np.empty(len(points), np.int64)
    cell_of[order] = np.repeat(np.arange(counts.size), counts)
    first = rng.integers(0, len(points), n)
    home = cell_of[first]
    picks = [
        order[starts[home] + (rng.random(n) * counts[home]).astype(np.int64)] for _ in range(2)
    ]
    return points[first], points[picks[0]], points[picks[1]]


def _tilted_planes(
    points: np.ndarray, c: PanelPoleConfig, rng: np.random.Generator
) -> list[tuple[np.ndarray, float]]:
    """Sequential RANSAC: the best tilted plane, its inliers removed, again, up to `max_rows`."""
    lo, hi = np.cos(np.deg2rad(c.tilt_max_deg)), np.cos(np.deg2rad(c.tilt_min_deg))
    planes = []
    remaining = points
    for _ in range(c.max_rows):
        if len(remaining) < c.min_panel_points:
            break
        sub = (
            remaining
            if len(remaining) <= 2000
            else remaining[rng.choice(len(remaining), 2000, replace=False)]
        )
        a, b, d = local_triples(sub, c.iterations, c.sample_cell, rng)
        normal = cross(b - a, d - a)
        norm = np.linalg.norm(normal, axis=1)
        ok = norm > 1e-9
        normal = normal / np.where(ok, norm, 1.0)[:, None]
        normal *= np.where(normal[:, 2] < 0, -1.0, 1.0)[:, None]
        ok &= (normal[:, 2] >= lo) & (normal[:, 2] <= hi)
        offset = -np.einsum("ij,ij->i", normal, a)
        # A plane through the sensor is seen edge-on: beams graze it, and what lies behind it
        # is undefined; no panel is seen that way, vegetation around the sensor is.
        ok &= np.abs(offset) >= 3 * c.panel_distance
        counts = opaque_contrast(sub @ normal.T + offset, offset, c.panel_distance)
        counts[~ok] = 0
        k = int(np.argmax(counts))
        if counts[k] * len(remaining) / len(sub) < c.min_panel_points:
            break
        n, o = normal[k], float(offset[k])
        inliers = np.abs(remaining @ n + o) < c.panel_distance
        fit = remaining[inliers]
        centroid = fit.mean(axis=0)
        refined = np.linalg.svd(fit - centroid, full_matrices=False)[2][2]
        refined *= 1.0 if refined[2] >= 0 else -1.0
        if lo <= refined[2] <= hi:
            n, o = refined, float(-refined @ centroid)
            inliers = np.abs(remaining @ n + o) < c.panel_distance
        planes.append((n, o))
        remaining = remaining[~inliers]
    return planes


def find_poles(
    xyh: np.ndarray, c: PanelPoleConfig, ceiling: float, shift: float = 0.0
) -> np.ndarray:
    """Mask of the points (levelled x, y and height above the ground) on a plumb line in their
    `block` × `block` cell.

    All blocks at once: each block's hypothesis is the vertical line through its densest 5 cm
    column of returns (where a pole piles them up); its inliers are the points within
    `pole_radius`. A block has a pole if the line holds `min_pole_points`, spans 0.3 m in height,
    is several times denser than the block around it (vegetation is not), and reaches no higher
    than `ceiling`, the panels' top: a pole holds a panel up, a fence post or a trunk stands taller.
    """
    if len(xyh) == 0:
        return np.zeros(0, bool)
    xy = xyh[:, :2] + shift
    block_key = np.floor(xy / c.block).astype(np.int64)
    _, block = np.unique(block_key[:, 0] * 2_000_003 + block_key[:, 1], return_inverse=True)
    n_blocks = int(block.max()) + 1
    fine = np.floor(xy / 0.05).astype(np.int64)
    _, column, column_count = np.unique(
        (block * 4_000_037 + fine[:, 0] * 2_003 + fine[:, 1]),
        return_inverse=True,
        return_counts=True,
    )
    # densest column of each block
    column_block = np.zeros(column_count.size, np.int64)
    column_block[column] = block
    order = np.lexsort((-column_count, column_block))
    first = order[np.r_[True, np.diff(column_block[order]) != 0]]
    best_column = np.full(n_blocks, -1)
    best_column[column_block[first]] = first
    in_best = column == best_column[block]
    sums = np.stack(
        [np.bincount(block[in_best], weights=xy[in_best, k], minlength=n_blocks) for k in (0, 1)],
        axis=1,
    )
    anchor = sums / np.maximum(np.bincount(block[in_best], minlength=n_blocks), 1)[:, None]
    inlier = np.linalg.norm(xy - anchor[block], axis=1) < c.pole_radius
    count = np.bincount(block[inlier], minlength=n_blocks)
    z = xyh[:, 2]
    top = np.full(n_blocks, -np.inf)
    bottom = np.full(n_blocks, np.inf)
    np.maximum.at(top, block[inlier], z[inlier])
    np.minimum.at(bottom, block[inlier], z[inlier])
    per_block = np.bincount(block, minlength=n_blocks)
    expected = per_block * np.pi * c.pole_radius**2 / c.block**2
    pole = (count >= c.min_pole_points) & (top - bottom >= 0.3) & (count >= 4 * expected)
    pole &= top <= ceiling
    return inlier & pole[block]


def _dense_band(
    on_plane: np.ndarray, behind: np.ndarray, width: float, floor: float = 0.1
) -> tuple[float, float] | None:
    """The contiguous run of `width` bins of the values `on_plane` around the fullest one, each
    holding over `floor` of its count and fewer values `behind` the plane (a bin across
    vegetation holds as many behind the plane as on it); the run bridges single bins that
    fail, as the gaps between a table's modules."""
    if on_plane.size == 0:
        return None
    lo = on_plane.min()
    counts = np.bincount(np.floor((on_plane - lo) / width).astype(np.int64))
    over = np.floor((behind - lo) / width).astype(np.int64)
    inside = (over >= 0) & (over < counts.size)
    over_counts = np.bincount(over[inside], minlength=counts.size)
    peak = int(np.argmax(counts - over_counts))
    full = (counts >= floor * counts[peak]) & (over_counts < counts)
    full = np.r_[False, full, False]  # padded: bin k is full[k + 1]
    a = peak + 1
    while full[a - 1] or (a > 1 and full[a - 2]):  # across a gap of one bin between modules
        a -= 1 if full[a - 1] else 2
    b = peak + 1
    while full[b + 1] or (b + 2 < full.size and full[b + 2]):
        b += 1 if full[b + 1] else 2
    a, b = a - 1, b - 1
    return lo + a * width, lo + (b + 1) * width


def row_direction(xy: np.ndarray) -> np.ndarray:
    """The horizontal direction along which a plane's inliers stretch (their principal axis):
    a row runs along the rows' grade, which on a slope along the row turns the plane's
    horizontal lines away from the row (by 7 degrees for a 25-degree panel on a 6% grade)."""
    centred = xy - xy.mean(axis=0)
    return np.linalg.eigh(centred.T @ centred)[1][:, 1]


def levelling(gravity: np.ndarray | None) -> np.ndarray:
    """Rotation from the scan's frame to one whose z is up against `gravity` (the identity
    without it), its x the sensor's x levelled: tilts and verticality are judged against the
    plumb line, not against a sensor that pitches and rolls with the ground under it."""
    if gravity is None:
        return np.eye(3)
    up = -np.asarray(gravity, float) / np.linalg.norm(gravity)
    forward = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    forward -= (forward @ up) * up
    forward /= np.linalg.norm(forward)
    return np.stack([forward, np.cross(up, forward), up])


class PanelPole(Filter):
    """Keeps panels (every row in view) and the poles of the rows; drops ground and vegetation."""

    name = "panel_pole"
    Config = PanelPoleConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: PanelPoleConfig = self.config
        p = scan.points
        # along the sensor's z: it tilts with the ground under the vehicle, so a grade does not
        # put a local window's lowest return at its downhill edge, as a level grid would
        height = height_above_ground(p, np.array([0.0, 0.0, 1.0]), c)
        return panels_and_poles(p @ levelling(scan.gravity).T, height, c)


def panels_and_poles(p: np.ndarray, height: np.ndarray, c: PanelPoleConfig) -> np.ndarray:
    """Mask of the panel and pole points among `p` (levelled: z up), each `height` above the
    ground."""
    panel = panel_points(p, height, c)
    return panel | pole_points(p, height, panel, c)


def panel_points(p: np.ndarray, height: np.ndarray, c: PanelPoleConfig) -> np.ndarray:
    """Mask of the panel points among `p` (levelled: z up), each `height` above the ground."""
    rng = np.random.default_rng(c.seed)
    keep = np.zeros(len(p), bool)
    planes = _tilted_planes(p[height > c.height_gate], c, rng)
    if not planes:
        return keep
    high_enough = height > c.min_panel_height
    for n, o in planes:
        signed = p @ n + o
        on_plane = (np.abs(signed) < c.panel_distance) & high_enough
        hidden = behind(signed, o, c.panel_distance) & high_enough
        if on_plane.sum() < 3:
            continue
        # The panel is a band of the infinite plane: across the row (coordinate u) its
        # inliers pile up over the panel's width, with nothing behind the plane; inliers
        # elsewhere are vegetation, with as many again behind them.
        along = row_direction(p[on_plane, :2])
        u = p[:, :2] @ np.array([-along[1], along[0]])
        band = _dense_band(u[on_plane], u[hidden], 0.1)
        if band is not None:
            keep |= on_plane & (u >= band[0]) & (u <= band[1])
    return keep


def pole_points(
    p: np.ndarray, height: np.ndarray, panel: np.ndarray, c: PanelPoleConfig
) -> np.ndarray:
    """Mask of the pole points among `p` beside the `panel` points found (none without them):
    anywhere, not only under those panels, since the rows behind the nearest one hide their
    panels from a sensor in the corridor, not the poles beneath them."""
    pole = np.zeros(len(p), bool)
    if not panel.any():
        return pole
    candidates = np.flatnonzero(~panel & (height > c.min_pole_height))
    xyh = np.c_[p[candidates, :2], height[candidates]]
    ceiling = float(height[panel].max())
    for shift in (0.0, 0.5 * c.block):  # a second, offset grid catches poles on block edges
        pole[candidates[find_poles(xyh, c, ceiling, shift)]] = True
    return pole
