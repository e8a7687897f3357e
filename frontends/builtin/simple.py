"""The simple filters: none, crop, min_height, voxel, random_sample, statistical_outlier."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from scipy.ndimage import minimum_filter
from scipy.spatial import cKDTree

from frontends.base import Filter, FilterConfig
from slam.geometry.voxel_hash import first_in_voxel
from slam.io.records import Scan


class NoFilter(Filter):
    """Keeps everything: the baseline every variant is compared with."""

    name = "none"

    def keep(self, scan: Scan) -> np.ndarray:
        return np.ones(len(scan), bool)


class CropConfig(FilterConfig):
    min_range: float = Field(0.0, ge=0, description="m: closer returns are dropped")
    max_range: float = Field(200.0, gt=0, description="m: farther returns are dropped")
    body_min: tuple[float, float, float] | None = Field(
        None, description="vehicle box corner, sensor frame (m)"
    )
    body_max: tuple[float, float, float] | None = Field(None, description="opposite corner")

    @model_validator(mode="after")
    def _consistent(self) -> CropConfig:
        if self.max_range <= self.min_range:
            raise ValueError("max_range must exceed min_range")
        if (self.body_min is None) != (self.body_max is None):
            raise ValueError("body_min and body_max go together")
        if self.body_min is not None and any(
            a >= b for a, b in zip(self.body_min, self.body_max, strict=True)
        ):
            raise ValueError("body_min must be below body_max on every axis")
        return self


class Crop(Filter):
    """Range limits, and a box around the vehicle body (its own returns)."""

    name = "crop"
    Config = CropConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: CropConfig = self.config
        r = np.linalg.norm(scan.points, axis=1)
        keep = (r >= c.min_range) & (r <= c.max_range)
        if c.body_min is not None:
            inside = np.all((scan.points >= c.body_min) & (scan.points <= c.body_max), axis=1)
            keep &= ~inside
        return keep


class GroundReferenceConfig(FilterConfig):
    """Where a filter measures heights from: the plane under the sensor or the local ground."""

    reference: Literal["sensor", "local"] = Field(
        "sensor",
        description="which ground: 'sensor', a level plane mount_height under the sensor (the "
        "thesis' filter); 'local', the lowest return around each point (follows the terrain)",
    )
    mount_height: float = Field(1.0, gt=0, description="m, sensor above the ground ('sensor')")
    ground_cell: float = Field(1.0, gt=0, description="m: grid cell of the local ground")
    ground_window: int = Field(
        1, ge=0, description="cells each side whose lowest return is the local ground"
    )


def height_above_ground(points: np.ndarray, up: np.ndarray, c: GroundReferenceConfig) -> np.ndarray:
    """Per point, its height along the unit `up` above the ground `c.reference` names."""
    height = points @ up
    if c.reference == "sensor":
        return height + c.mount_height
    return height - local_ground(points, up, c.ground_cell, c.ground_window)


class MinHeightConfig(GroundReferenceConfig):
    height: float = Field(0.5, description="m above the ground")


class MinHeight(Filter):
    """Drops points lower than `height` above the ground; measured along gravity where the scan
    carries it (from the IMU), else along the sensor's z axis.

    The plane under the sensor rises and falls with the sensor: on undulating ground its cut
    through the vegetation is a level sheet of returns that moves with the sensor, and the
    scan matcher holds it still (on the simulated serpentine, odometry 0.145 m mean error
    against 0.030 m unfiltered; 0.038 m cut at the true terrain). The local ground is where the
    world puts it, whatever the sensor's height."""

    name = "min_height"
    Config = MinHeightConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: MinHeightConfig = self.config
        up = np.array([0.0, 0.0, 1.0]) if scan.gravity is None else -np.asarray(scan.gravity)
        up = up / np.linalg.norm(up)
        return height_above_ground(scan.points, up, c) >= c.height


class VoxelConfig(FilterConfig):
    size: float = Field(0.2, gt=0, description="m, voxel edge")


class Voxel(Filter):
    """Downsampling: one point per voxel, the first in scan order."""

    name = "voxel"
    Config = VoxelConfig

    def keep(self, scan: Scan) -> np.ndarray:
        keep = np.zeros(len(scan), bool)
        keep[first_in_voxel(scan.points, self.config.size)] = True
        return keep


class RandomSampleConfig(FilterConfig):
    fraction: float = Field(0.99, gt=0, le=1, description="share of each scan's points kept")
    seed: int = Field(0, ge=0, description="another seed draws other points")


class RandomSample(Filter):
    """Keeps a random share of the points, drawn afresh for each scan (seeded by its stamp, so
    a run is repeatable). Dropping a random 1% shows how much a score moves when a filter takes
    points that hold nothing in particular: the resolution of a filter comparison on one drive."""

    name = "random_sample"
    Config = RandomSampleConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: RandomSampleConfig = self.config
        nanoseconds = int(round(scan.stamp * 1e9)) % 2**63  # any stamp, even before 1970
        rng = np.random.default_rng([c.seed, nanoseconds])
        return rng.random(len(scan)) < c.fraction


class StatisticalOutlierConfig(FilterConfig):
    neighbors: int = Field(20, ge=1, description="k nearest neighbours")
    std_ratio: float = Field(
        2.0, gt=0, description="drop if mean distance > mean + std_ratio * std"
    )
    reference_range: float | None = Field(
        None,
        gt=0,
        description="m: beyond this range the mean distance is divided by (range / "
        "reference_range) ** range_exponent (a spinning LiDAR's returns spread with range); "
        "null = raw distances",
    )
    range_exponent: float = Field(
        1.0,
        ge=0,
        description="how fast the spacing grows: 1 on walls, 2 between rings on flat ground",
    )


class StatisticalOutlier(Filter):
    """Drops points whose mean distance to their k nearest neighbours is unusually large; with
    `reference_range`, large for their range (else every far return of a LiDAR is an outlier)."""

    name = "statistical_outlier"
    Config = StatisticalOutlierConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: StatisticalOutlierConfig = self.config
        if len(scan) <= c.neighbors:
            return np.ones(len(scan), bool)
        dist, _ = cKDTree(scan.points).query(scan.points, k=c.neighbors + 1, workers=-1)
        mean = dist[:, 1:].mean(axis=1)
        if c.reference_range is not None:
            r = np.linalg.norm(scan.points, axis=1)
            mean = mean / np.maximum(r / c.reference_range, 1.0) ** c.range_exponent
        return mean <= mean.mean() + c.std_ratio * mean.std()


def local_ground(points: np.ndarray, up: np.ndarray, cell: float, window: int) -> np.ndarray:
    """Per point, the height (along the unit `up`) of the lowest return within `window` cells of
    its own on a level grid of `cell` metres: the ground where any is seen nearby, else the
    lowest vegetation, never above the point itself."""
    if len(points) == 0:
        return np.zeros(0)
    east = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    east /= np.linalg.norm(east)
    level = points @ np.c_[east, np.cross(up, east)]
    ij = np.floor(level / cell).astype(np.int64)
    ij -= ij.min(axis=0) - window
    lowest = np.full(ij.max(axis=0) + 1 + window, np.inf)
    height = points @ up
    np.minimum.at(lowest, (ij[:, 0], ij[:, 1]), height)
    around = minimum_filter(lowest, size=2 * window + 1, mode="constant", cval=np.inf)
    return around[ij[:, 0], ij[:, 1]]
