"""Ground removal by RANSAC planes fitted per zone, so that sloped and uneven ground a few metres
away is removed too, not only the plane under the sensor."""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from frontends.base import Filter, FilterConfig
from frontends.builtin.ransac_zones import below_planes, zone_order, zone_planes
from slam.io.records import Scan


class RansacGroundConfig(FilterConfig):
    height_gate: float = Field(
        0.7, gt=0, description="m above a zone's lowest returns: ground candidates"
    )
    distance: float = Field(
        0.1, gt=0, description="m: points this close to (or below) the plane are ground"
    )
    max_tilt_deg: float = Field(
        15.0, gt=0, le=60, description="largest angle of a ground normal from vertical"
    )
    probability: float = Field(
        0.999, gt=0, lt=1, description="RANSAC confidence for the iteration count"
    )
    max_iterations: int = Field(256, ge=1)
    sample: int = Field(400, ge=10, description="candidates a hypothesis is scored on, per zone")
    zone_radii: tuple[float, ...] = Field(
        (0.0, 5.0, 10.0, 20.0, 40.0), description="m, ring edges of the zones"
    )
    sectors: int = Field(8, ge=1, description="sectors per ring")
    min_points: int = Field(
        30, ge=3, description="fewer candidates: the zone uses the central plane"
    )
    seed: int = 0

    @field_validator("zone_radii")
    @classmethod
    def _increasing(cls, radii: tuple[float, ...]) -> tuple[float, ...]:
        if (
            not radii
            or radii[0] != 0
            or any(b <= a for a, b in zip(radii[:-1], radii[1:], strict=True))
        ):
            raise ValueError("zone_radii must start at 0 and increase")
        return radii


class RansacGround(Filter):
    """Removes the ground: per polar zone (rings × sectors), a RANSAC plane under a tilt limit is
    fitted to the candidates near the zone's lowest returns; points close to or below it go."""

    name = "ransac_ground"
    Config = RansacGroundConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: RansacGroundConfig = self.config
        p = np.ascontiguousarray(scan.points, dtype=np.float64)
        if len(p) < 3:
            return np.ones(len(p), bool)
        radii = np.asarray(c.zone_radii, dtype=np.float64)
        zone, order, starts = zone_order(p, radii, c.sectors)
        args = (
            c.height_gate,
            c.distance,
            float(np.cos(np.deg2rad(c.max_tilt_deg))),
            c.probability,
            c.max_iterations,
            c.sample,
            c.min_points,
            c.seed,
        )
        planes = zone_planes(p, order, starts, *args)
        missing = np.isnan(planes[:, 0])
        if missing.any():
            # Zones too sparse for their own plane use the one near the sensor.
            near = np.flatnonzero(np.hypot(p[::4, 0], p[::4, 1]) < max(radii[1], 1e-3) * 2) * 4
            central = zone_planes(p, near, np.array([0, near.size]), *args)[0]
            planes[missing] = central
        return ~below_planes(p, zone, planes, c.distance)
