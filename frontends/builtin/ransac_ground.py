"""Ground removal by RANSAC planes fitted per zone, so that sloped and uneven ground a few metres
away is removed too, not only the plane under the sensor."""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from frontends.base import Filter, FilterConfig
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


def low_level(z: np.ndarray, fraction: float = 0.05) -> float:
    """The height below which `fraction` of the points lie (a cheap percentile)."""
    k = int(fraction * (len(z) - 1))
    return float(np.partition(z, k)[k])


def fit_plane(
    points: np.ndarray, config: RansacGroundConfig, rng: np.random.Generator
) -> tuple[np.ndarray, float] | None:
    """(unit normal with n_z > 0, offset d) of the dominant near-horizontal plane n.p + d = 0.

    Hypotheses are drawn 32 at a time and scored on a subsample; the number of iterations adapts
    to the best inlier ratio so far; the winner is refined by least squares on its inliers.
    """
    if len(points) < 3:
        return None
    sub = (
        points
        if len(points) <= config.sample
        else points[rng.choice(len(points), config.sample, replace=False)]
    )
    min_nz = np.cos(np.deg2rad(config.max_tilt_deg))
    best_count, best = 0, None
    needed, done = config.max_iterations, 0
    while done < min(needed, config.max_iterations):
        batch = min(32, config.max_iterations - done)
        idx = rng.integers(0, len(sub), (batch, 3))
        a, b, c = sub[idx[:, 0]], sub[idx[:, 1]], sub[idx[:, 2]]
        normal = cross(b - a, c - a)
        norm = np.linalg.norm(normal, axis=1)
        ok = norm > 1e-9
        normal = normal / np.where(ok, norm, 1.0)[:, None]
        normal *= np.where(normal[:, 2] < 0, -1.0, 1.0)[:, None]
        ok &= normal[:, 2] >= min_nz
        offset = -np.einsum("ij,ij->i", normal, a)
        counts = (np.abs(sub @ normal.T + offset) < config.distance).sum(axis=0)
        counts[~ok] = 0
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_count, best = int(counts[k]), (normal[k], float(offset[k]))
            ratio = best_count / len(sub)
            if ratio >= 1.0:
                needed = 0
            else:
                needed = int(np.ceil(np.log(1 - config.probability) / np.log(1 - ratio**3)))
        done += batch
    if best is None:
        return None
    normal, offset = best
    inliers = points[np.abs(points @ normal + offset) < config.distance]
    if len(inliers) >= 3:
        centroid = inliers.mean(axis=0)
        centred = inliers - centroid
        refined = np.linalg.eigh(centred.T @ centred)[1][:, 0]  # least-variance direction
        refined *= 1.0 if refined[2] >= 0 else -1.0
        if refined[2] >= min_nz:
            normal, offset = refined, float(-refined @ centroid)
    return normal, offset


class RansacGround(Filter):
    """Removes the ground: per polar zone (rings × sectors), a RANSAC plane under a tilt limit is
    fitted to the candidates near the zone's lowest returns; points close to or below it go."""

    name = "ransac_ground"
    Config = RansacGroundConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: RansacGroundConfig = self.config
        rng = np.random.default_rng(c.seed)
        p = scan.points
        keep = np.ones(len(p), bool)
        if len(p) < 3:
            return keep
        radius = np.hypot(p[:, 0], p[:, 1])
        ring = np.searchsorted(np.asarray(c.zone_radii), radius, side="right") - 1
        sector = (
            np.floor((np.arctan2(p[:, 1], p[:, 0]) + np.pi) / (2 * np.pi) * c.sectors).astype(int)
            % c.sectors
        )
        zone = ring * c.sectors + sector
        order = np.argsort(zone, kind="stable")
        bounds = np.searchsorted(zone[order], np.arange(len(c.zone_radii) * c.sectors + 1))
        central = self._central_plane(p, radius, c, rng)
        for z in range(len(bounds) - 1):
            members = order[bounds[z] : bounds[z + 1]]
            if members.size == 0:
                continue
            zp = p[members]
            low = low_level(zp[:, 2])
            candidates = zp[zp[:, 2] < low + c.height_gate]
            plane = fit_plane(candidates, c, rng) if len(candidates) >= c.min_points else None
            plane = plane or central
            if plane is None:
                continue
            normal, offset = plane
            height = zp @ normal + offset
            keep[members[height < c.distance]] = False
        return keep

    @staticmethod
    def _central_plane(
        p: np.ndarray, radius: np.ndarray, c: RansacGroundConfig, rng: np.random.Generator
    ) -> tuple[np.ndarray, float] | None:
        """The plane near the sensor, for zones too sparse to fit their own."""
        near = p[radius < max(c.zone_radii[1], 1e-3) * 2]
        if len(near) < c.min_points:
            return None
        low = low_level(near[:, 2])
        return fit_plane(near[near[:, 2] < low + c.height_gate], c, rng)
