"""An RTK receiver (after the u-blox ZED-F9P) whose quality follows the sky the panels leave open.

Quality comes from the elevation up to which the nearest rows block the sky at the antenna: open sky
gives RTK-fixed (1-3 cm), the corridors' low panels float (decimetres), deeper obstruction single-point
(metres), under a panel no fix. A fix is regained only after `time_to_fix` seconds of open sky.
Errors are correlated in time (Gauss-Markov), as multipath errors are; the reported covariance is
what a receiver would say: of the right size for a fixed solution, optimistic for float.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d

from slam.io.records import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    STATUS_FIX,
    STATUS_GBAS_FIX,
    STATUS_NO_FIX,
    GnssFix,
)
from slam.sim.config import GnssConfig
from slam.sim.scene import Scene

QUALITIES = ("none", "single", "float", "fixed")  # worst to best
NONE_Q, SINGLE, FLOAT, FIXED = range(4)
# 1-sigma horizontal and vertical error (m), correlation time (s), reported/true sigma
ERROR_MODEL = {
    FIXED: (0.015, 0.025, 2.0, 1.0),
    FLOAT: (0.25, 0.40, 10.0, 0.6),
    SINGLE: (1.5, 2.5, 30.0, 0.8),
}
STATUS = {FIXED: STATUS_GBAS_FIX, FLOAT: STATUS_GBAS_FIX, SINGLE: STATUS_FIX, NONE_Q: STATUS_NO_FIX}


@dataclass
class GnssEpoch:
    """One epoch: the message, and the truth behind it."""

    fix: GnssFix
    truth_enu: np.ndarray
    truth_lla: tuple[float, float, float]
    quality: int
    sigma_h: float
    obstruction_deg: float


def sky_obstruction(scene: Scene, p: np.ndarray) -> float:
    """Elevation angle (deg) up to which panels hide the sky at antenna position p (world)."""
    x, y, z = p
    park = scene.config.park
    # Beyond a row end the sky opens; fade over 3 m.
    outside = max(scene.x_min - x, x - scene.x_max, 0.0)
    reach = max(0.0, 1.0 - outside / 3.0)
    if reach == 0.0:
        return 0.0
    worst = 0.0
    for row in scene.rows:
        if abs(row.y - y) > 3 * park.row_spacing:
            continue
        base = float(np.interp(x, (row.table_x0 + row.table_x1) / 2, row.table_base))
        if row.y_low <= y <= row.y_high and outside == 0.0:
            panel_z = base + park.low_edge + (y - row.y_low) * np.tan(scene.tilt)
            if panel_z > z:
                return 90.0
        for edge_y in (row.y_low, row.y_high):
            edge_z = base + park.low_edge + (edge_y - row.y_low) * np.tan(scene.tilt)
            dist = max(abs(edge_y - y), 0.05)
            worst = max(worst, np.degrees(np.arctan2(edge_z - z, dist)))
    return worst * reach


def target_quality(obstruction_deg: float) -> int:
    if obstruction_deg < 8.0:
        return FIXED
    if obstruction_deg < 20.0:
        return FLOAT
    if obstruction_deg < 50.0:
        return SINGLE
    return NONE_Q


class GnssReceiver:
    """Produces epochs at the antenna, one call per epoch in time order."""

    def __init__(self, config: GnssConfig, scene: Scene, rng: np.random.Generator) -> None:
        self.config = config
        self.scene = scene
        self.rng = rng
        self.quality = FIXED  # the receiver was running before the recording started
        self.better_since: float | None = None
        self.error = np.zeros(3)
        self.sigma = np.array([ERROR_MODEL[FIXED][0]] * 2 + [ERROR_MODEL[FIXED][1]])
        self.last_t: float | None = None

    def _update_quality(self, t: float, target: int) -> None:
        if target <= self.quality:
            self.quality = target
            self.better_since = None
            return
        if self.better_since is None:
            self.better_since = t
        needed = self.config.time_to_fix if target == FIXED else 1.0
        if t - self.better_since >= needed:
            self.quality = target
            self.better_since = None
        elif target == FIXED and self.quality < FLOAT and t - self.better_since >= 1.0:
            self.quality = FLOAT  # float comes first on the way to a fix

    def epoch(self, t: float, antenna_enu: np.ndarray) -> GnssEpoch:
        obstruction = (
            0.0 if self.config.model == "open" else sky_obstruction(self.scene, antenna_enu)
        )
        self._update_quality(
            t, FIXED if self.config.model == "open" else target_quality(obstruction)
        )
        lat0, lon0, alt0 = self.config.origin
        truth_lla = pymap3d.enu2geodetic(*antenna_enu, lat0, lon0, alt0)
        truth_lla = tuple(float(v) for v in truth_lla)
        stamp = float(t)
        if self.quality == NONE_Q:
            fix = GnssFix(
                stamp,
                np.nan,
                np.nan,
                np.nan,
                STATUS_NO_FIX,
                1,
                np.zeros((3, 3)),
                COVARIANCE_TYPE_UNKNOWN,
                self.config.frame_id,
            )
            self.last_t = t
            return GnssEpoch(fix, antenna_enu, truth_lla, NONE_Q, float("inf"), obstruction)
        sigma_h, sigma_v, corr, reported = ERROR_MODEL[self.quality]
        sigma = np.array([sigma_h, sigma_h, sigma_v])
        dt = 0.0 if self.last_t is None else t - self.last_t
        phi = np.exp(-dt / corr)
        self.error = self.error * (sigma / self.sigma) * phi + np.sqrt(
            1 - phi**2
        ) * sigma * self.rng.normal(size=3)
        self.sigma = sigma
        self.last_t = t
        measured = antenna_enu + self.error
        lat, lon, alt = pymap3d.enu2geodetic(*measured, lat0, lon0, alt0)
        cov = np.diag((sigma * reported) ** 2)
        fix = GnssFix(
            stamp,
            float(lat),
            float(lon),
            float(alt),
            STATUS[self.quality],
            1,
            cov,
            COVARIANCE_TYPE_DIAGONAL_KNOWN,
            self.config.frame_id,
        )
        return GnssEpoch(fix, antenna_enu, truth_lla, self.quality, sigma_h, obstruction)
