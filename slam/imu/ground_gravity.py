"""The ground's normal under the sensor in the first scan, to hold the IMU's gravity against:
a vehicle stands on the ground, so the two agree to within the slope it stands on, whatever the
mounting; an IMU rotation that tips gravity away from the ground is wrong (a turn about the
vertical keeps gravity where it is: the gyro check catches that one)."""

from __future__ import annotations

import numpy as np

RADIUS = (1.5, 12.0)  # m, horizontal: beyond the vehicle's own body, near enough to be dense
BELOW = 0.3  # m: ground points lie at least this far below the sensor
CELL = 0.5  # m: the lowest point of each cell is the ground there (not grass, not a panel)
TRIM = 0.1  # m: points farther from the plane are dropped before the fit is repeated
MIN_CELLS = 30


def lowest_per_cell(points: np.ndarray, cell: float) -> np.ndarray:
    """The lowest point of each horizontal grid cell."""
    keys = np.floor(points[:, :2] / cell).astype(np.int64)
    order = np.lexsort((points[:, 2], keys[:, 1], keys[:, 0]))
    sorted_keys = keys[order]
    first = np.r_[True, np.any(np.diff(sorted_keys, axis=0) != 0, axis=1)]
    return points[order[first]]


def ground_normal(points: np.ndarray) -> tuple[np.ndarray | None, int]:
    """Unit normal (pointing up, sensor frame) of the plane through the lowest points around
    the sensor, and how many cells it rests on; None where fewer than MIN_CELLS remain."""
    points = np.asarray(points, dtype=np.float64)
    distance = np.hypot(points[:, 0], points[:, 1])
    near = points[(distance >= RADIUS[0]) & (distance <= RADIUS[1]) & (points[:, 2] < -BELOW)]
    ground = lowest_per_cell(near, CELL) if len(near) else near
    for _ in range(3):
        if len(ground) < MIN_CELLS:
            return None, len(ground)
        design = np.c_[ground[:, :2], np.ones(len(ground))]
        plane, *_ = np.linalg.lstsq(design, ground[:, 2], rcond=None)
        residual = ground[:, 2] - design @ plane
        kept = np.abs(residual) <= TRIM
        if kept.all():
            break
        ground = ground[kept]
    normal = np.array([-plane[0], -plane[1], 1.0])
    return normal / np.linalg.norm(normal), len(ground)


def tilt_degrees(gravity: np.ndarray, normal: np.ndarray) -> float:
    """Angle between the up that gravity says (its opposite) and the ground's normal."""
    cos = float(np.clip(-np.dot(gravity, normal), -1.0, 1.0))
    return float(np.degrees(np.arccos(cos)))
