"""The ground under a whole map, from the lowest return of each cell: under tall grass the
ground shows only through gaps near the sensor's path, so a cell's lowest return is the ground
there or the grass above it. Grass-only cells stand out above a grey opening of the lows (which
keeps planes and removes humps narrower than its window) at some window size; the cells left
are the ground, and a smooth surface through them, wider where they are sparse, is a first
DTM. The openings and the surface work on the lows less the plane that fits them best, so that a
sloping park's edges are not cut off as humps nor pulled towards the inside.

A cell's lowest return lies below the ground by the map's noise; the DTM is the same smooth
surface through the mean of each ground cell's returns from `band` below the first one to
`above` over it (`GroundBand`, a second pass over the map): higher returns are the grass at the
ground's foot, densest there. Where the ground shows, many returns lie in that
band; a cell holding only a few is a plateau of grass lows wider than the openings (far from
the sensor's path under high grass), and the surface passes it by.

The lows and the band's sums are gathered chunk by chunk (`LowGrid.add`, `GroundBand.add`), so
the whole map never sits in memory; the grids (a few floats a cell) are the only global state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from slam.export.ground import GroundModel


@dataclass(frozen=True)
class TerrainConfig:
    cell: float = 0.5  # m, cell of the lows and of the ground model
    windows: tuple[float, ...] = (1.0, 2.0, 4.0, 8.0, 16.0)  # m, openings, small to large
    rise: float = 0.05  # m a ground cell's low may stand above an opening of any window
    bend: float = 0.0005  # 1/m: the allowance grows by this times the window squared
    smoothing: tuple[float, ...] = (0.5, 2.0, 8.0)  # m, surfaces tried, narrow first
    support: float = 0.05  # share of a Gaussian's weight on ground cells to trust its surface
    band: float = 0.08  # m either side of the first surface: a ground cell's ground returns
    above: float = 0.03  # m over the first surface: higher returns are grass at its foot
    min_returns: int = 8  # in the band: fewer is a grass blade's low, not the ground seen


class LowGrid:
    """The lowest z of each `cell` cell over a box, updated as chunks of points stream past."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, cell: float) -> None:
        self.grid = GroundModel.empty(np.asarray(lower), np.asarray(upper), cell)
        self.grid.heights[:] = np.inf

    def add(self, points: np.ndarray) -> None:
        g = self.grid
        ij = np.floor((points[:, :2] - (g.x0, g.y0)) / g.cell).astype(np.int64)
        shape = np.array(g.heights.shape)
        ok = np.all((ij >= 0) & (ij < shape), axis=1)
        np.minimum.at(g.heights, (ij[ok, 0], ij[ok, 1]), points[ok, 2])


def _nearest_fill(values: np.ndarray, known: np.ndarray) -> np.ndarray:
    _, (i, j) = ndimage.distance_transform_edt(~known, return_indices=True)
    return values[i, j]


def ground_cells(low: np.ndarray, c: TerrainConfig) -> np.ndarray:
    """Mask of the cells whose low is the ground: within the allowance of the grey opening of
    the ground lows at every window (the lows of rejected cells give way to their nearest
    ground neighbour's before the next, wider opening)."""
    seen = np.isfinite(low)
    ground = seen.copy()
    for window in c.windows:
        if not ground.any():
            break
        size = max(3, int(round(window / c.cell)) | 1)
        filled = _nearest_fill(np.where(ground, low, 0.0), ground)
        opened = ndimage.grey_opening(filled, size=(size, size))
        ground &= low - opened < c.rise + c.bend * window**2
    return ground


def smooth_surface(low: np.ndarray, ground: np.ndarray, c: TerrainConfig) -> np.ndarray:
    """Heights everywhere: a normalised Gaussian average of the ground lows, the narrowest
    with enough ground under it; beyond all of them the nearest value."""
    surface = np.full(low.shape, np.nan)
    values = np.where(ground, low, 0.0)
    for sigma in c.smoothing:
        s = sigma / c.cell
        weight = ndimage.gaussian_filter(ground.astype(np.float64), s, mode="constant")
        total = ndimage.gaussian_filter(values, s, mode="constant")
        take = np.isnan(surface) & (weight > c.support)
        surface[take] = total[take] / weight[take]
    known = np.isfinite(surface)
    if not known.any():
        return surface
    return surface if known.all() else _nearest_fill(surface, known)


def _trend(values: np.ndarray) -> np.ndarray:
    """The least-squares plane through the known `values` of a grid, over the whole grid."""
    i, j = np.indices(values.shape)
    known = np.isfinite(values)
    design = np.c_[np.ones(known.sum()), i[known], j[known]]
    a, b, c = np.linalg.lstsq(design, values[known], rcond=None)[0]
    return a + b * i + c * j


def _detrended_surface(heights: np.ndarray, ground: np.ndarray, c: TerrainConfig) -> np.ndarray:
    """`smooth_surface` through the ground cells of `heights`, less their plane and back."""
    trend = _trend(np.where(ground, heights, np.nan))
    return smooth_surface(heights - trend, ground, c) + trend


class GroundBand:
    """The second pass: per ground cell, the count of the returns within `band` of the first
    surface, and the sum and count of those no more than `above` over it, as chunks of points
    stream past."""

    def __init__(self, lows: LowGrid, config: TerrainConfig | None = None) -> None:
        self.config = c = config or TerrainConfig()
        g = lows.grid
        self.x0, self.y0, self.cell = g.x0, g.y0, g.cell
        heights = np.where(np.isfinite(g.heights), g.heights, np.nan)
        self.ground = np.zeros(heights.shape, bool)
        self.first = GroundModel(g.x0, g.y0, g.cell, heights)
        if np.isfinite(heights).any():
            trend = _trend(heights)
            self.ground = ground_cells(heights - trend, c)
        if self.ground.any():
            self.first.heights = _detrended_surface(heights, self.ground, c)
        self.count = np.zeros(heights.shape)
        self.sum = np.zeros(heights.shape)
        self.low = np.zeros(heights.shape)

    def add(self, points: np.ndarray) -> None:
        if not self.ground.any():
            return
        ij = np.floor((points[:, :2] - (self.x0, self.y0)) / self.cell).astype(np.int64)
        shape = np.array(self.ground.shape)
        inside = np.all((ij >= 0) & (ij < shape), axis=1)
        ij, z = ij[inside], points[inside, 2]
        dz = z - self.first.at(*points[inside, :2].T)
        near = (np.abs(dz) <= self.config.band) & self.ground[ij[:, 0], ij[:, 1]]
        np.add.at(self.count, (ij[near, 0], ij[near, 1]), 1.0)
        low = near & (dz <= self.config.above)
        np.add.at(self.sum, (ij[low, 0], ij[low, 1]), z[low])
        np.add.at(self.low, (ij[low, 0], ij[low, 1]), 1.0)

    def model(self) -> GroundModel:
        """The DTM: the smooth surface through the mean returns of the ground cells that hold
        enough of them."""
        held = (self.count >= self.config.min_returns) & (self.low > 0)
        if not held.any():
            return self.first
        mean = np.where(held, self.sum / np.maximum(self.low, 1.0), np.nan)
        return GroundModel(self.x0, self.y0, self.cell, _detrended_surface(mean, held, self.config))


def map_terrain(points: np.ndarray, config: TerrainConfig | None = None) -> GroundModel:
    """The DTM of a cloud held in memory."""
    c = config or TerrainConfig()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return GroundModel.empty(np.zeros(2), np.zeros(2), c.cell)
    lows = LowGrid(points.min(axis=0), points.max(axis=0), c.cell)
    lows.add(points)
    band = GroundBand(lows, c)
    band.add(points)
    return band.model()
