"""The map's rasters, accumulated cell by cell as the points stream past, and written as
cloud-optimised GeoTIFFs (tiled, with overviews) with a nodata value.

- dtm: the ground height under the cell's points (mean of the ground model at them)
- dsm: the highest point in the cell
- vegetation_height: the highest vegetation above the ground (0 where only ground is seen);
  panels, poles and rails do not count
- intensity: the mean intensity of the cell's points
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from rasterio.transform import from_origin

from slam.export import classes as cls
from slam.io.atomic import atomic_path

NODATA = -9999.0
RASTERS = ("dtm", "dsm", "vegetation_height", "intensity")


@dataclass(frozen=True)
class RasterGrid:
    """North-up cells of `cell` m: column c spans x0 + [c, c + 1) cell, row r spans
    y_top - [r, r + 1) cell."""

    x0: float
    y_top: float
    cell: float
    rows: int
    columns: int

    @classmethod
    def covering(cls, lower: np.ndarray, upper: np.ndarray, cell: float) -> RasterGrid:
        """The grid, aligned to multiples of `cell`, over the box `lower`-`upper` (x, y)."""
        x0 = np.floor(lower[0] / cell) * cell
        y_top = (np.floor(upper[1] / cell) + 1) * cell
        columns = int(np.floor((upper[0] - x0) / cell)) + 1
        rows = int(np.rint((y_top - np.floor(lower[1] / cell) * cell) / cell))
        return cls(float(x0), float(y_top), cell, rows, columns)

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat cell index of each point, and which points fall on the grid."""
        col = np.floor((xy[:, 0] - self.x0) / self.cell).astype(np.int64)
        row = np.floor((self.y_top - xy[:, 1]) / self.cell).astype(np.int64)
        ok = (col >= 0) & (col < self.columns) & (row >= 0) & (row < self.rows)
        return row[ok] * self.columns + col[ok], ok

    @property
    def transform(self) -> rasterio.Affine:
        return from_origin(self.x0, self.y_top, self.cell, self.cell)


class SurfaceRasters:
    """Per-cell sums and extremes of the points added so far (about 24 bytes a cell)."""

    def __init__(self, grid: RasterGrid) -> None:
        self.grid = grid
        n = grid.rows * grid.columns
        self.count = np.zeros(n, np.uint32)
        self.ground_sum = np.zeros(n, np.float64)
        self.top = np.full(n, -np.inf, np.float32)
        self.vegetation = np.full(n, -np.inf, np.float32)
        self.intensity_sum = np.zeros(n, np.float32)

    def add(
        self,
        xyz: np.ndarray,
        height: np.ndarray,
        classes: np.ndarray,
        intensity: np.ndarray | None,
    ) -> None:
        """Points in the export CRS, each `height` above the ground, with their classes."""
        cell, ok = self.grid.cells(xyz)
        z, height, classes = xyz[ok, 2], height[ok], classes[ok]
        self.count += np.bincount(cell, minlength=self.count.size).astype(np.uint32)
        self.ground_sum += np.bincount(cell, weights=z - height, minlength=self.count.size)
        np.maximum.at(self.top, cell, z.astype(np.float32))
        grows = np.isin(classes, cls.VEGETATION)
        np.maximum.at(self.vegetation, cell[grows], height[grows].astype(np.float32))
        bare = classes == cls.GROUND
        np.maximum.at(self.vegetation, cell[bare], np.float32(0.0))
        if intensity is not None:
            self.intensity_sum += np.bincount(
                cell, weights=intensity[ok], minlength=self.count.size
            ).astype(np.float32)

    def layers(self) -> dict[str, np.ndarray]:
        """Each raster as a (rows, columns) float32 array, NODATA where the cell had no point
        (or, for the vegetation height, neither vegetation nor ground)."""
        seen = self.count > 0
        count = np.maximum(self.count, 1)

        def shaped(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
            return (
                np.where(valid, values, NODATA)
                .astype(np.float32)
                .reshape(self.grid.rows, self.grid.columns)
            )

        return {
            "dtm": shaped(self.ground_sum / count, seen),
            "dsm": shaped(self.top, seen),
            "vegetation_height": shaped(np.maximum(self.vegetation, 0), self.vegetation > -np.inf),
            "intensity": shaped(self.intensity_sum / count, seen),
        }


def write_cog(path: Path, values: np.ndarray, grid: RasterGrid, crs: pyproj.CRS | None) -> None:
    """One float32 band as a cloud-optimised GeoTIFF, written atomically."""
    with atomic_path(path) as tmp:
        with rasterio.open(
            tmp,
            "w",
            driver="COG",
            width=grid.columns,
            height=grid.rows,
            count=1,
            dtype="float32",
            crs=None if crs is None else rasterio.crs.CRS.from_wkt(crs.to_wkt()),
            transform=grid.transform,
            nodata=NODATA,
            compress="deflate",
        ) as dataset:
            dataset.write(values, 1)
