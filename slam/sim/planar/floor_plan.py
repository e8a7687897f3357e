"""A planar laser scanner in a floor plan of walls and round objects: what the 2D tests and the
docs' pictures are made from. Walls that return nothing (glass) are simply left out of the plan."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slam.planar.lines import nearest_segment


@dataclass
class FloorPlan:
    """Walls as segments (x1, y1, x2, y2) and round objects as circles (cx, cy, r), metres."""

    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        self.segments = np.asarray(self.segments, dtype=np.float64).reshape(-1, 4)
        self.circles = np.asarray(self.circles, dtype=np.float64).reshape(-1, 3)


def box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The four sides of an axis-aligned box as segments."""
    return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]])


def cast_rays(origins: np.ndarray, angles: np.ndarray, plan: FloorPlan) -> np.ndarray:
    """Range to the first wall or circle along each ray from `origins` ((2,) or one (x, y) per
    ray) at world `angles`; inf where a ray hits nothing."""
    angles = np.asarray(angles, dtype=np.float64)
    o = np.broadcast_to(np.asarray(origins, dtype=np.float64), (len(angles), 2))
    d = np.column_stack([np.cos(angles), np.sin(angles)])  # (N, 2)
    best = np.full(len(angles), np.inf)
    if len(plan.segments):
        a, b = plan.segments[:, :2], plan.segments[:, 2:]
        e = b - a  # (S, 2)
        ao = a[None] - o[:, None]  # (N, S, 2)
        denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # (N, S)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ao[..., 0] * e[None, :, 1] - ao[..., 1] * e[None, :, 0]) / denom
            s = (ao[..., 0] * d[:, None, 1] - ao[..., 1] * d[:, None, 0]) / denom
        hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (s >= 0) & (s <= 1)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    for cx, cy, r in plan.circles:
        oc = o - (cx, cy)
        half_b = np.einsum("ij,ij->i", d, oc)
        disc = half_b**2 - (np.einsum("ij,ij->i", oc, oc) - r * r)
        root = np.sqrt(np.maximum(disc, 0.0))
        near, far = -half_b - root, -half_b + root
        t = np.where(near > 1e-9, near, far)
        best = np.minimum(best, np.where((disc >= 0) & (t > 1e-9), t, np.inf))
    return best


@dataclass
class PlanarScanner:
    """A 2D laser scanner: rays from `angle_min` in steps of `increment` (radians), Gaussian range
    noise, returns outside [range_min, range_max] reported as inf like a real driver's."""

    angle_min: float = -np.pi
    angle_max: float = np.pi
    increment: float = np.deg2rad(0.5)
    range_min: float = 0.1
    range_max: float = 12.0
    noise: float = 0.005
    scan_time: float = 0.1  # seconds from the first ray to the last

    @property
    def angles(self) -> np.ndarray:
        n = int(np.floor((self.angle_max - self.angle_min) / self.increment + 1e-9))
        return self.angle_min + np.arange(n) * self.increment

    @property
    def time_increment(self) -> float:
        return self.scan_time / max(len(self.angles), 1)

    def scan(self, plan: FloorPlan, poses: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Ranges seen from one pose (x, y, yaw), or from one pose per ray ((rays, 3): a scanner
        on the move)."""
        angles = self.angles
        p = np.broadcast_to(np.asarray(poses, dtype=np.float64), (len(angles), 3))
        ranges = cast_rays(p[:, :2], p[:, 2] + angles, plan)
        ranges = ranges + rng.normal(0.0, self.noise, ranges.shape)
        ranges[(ranges < self.range_min) | (ranges > self.range_max)] = np.inf
        return ranges


def distance_to_plan(points: np.ndarray, plan: FloorPlan) -> np.ndarray:
    """Each point's distance to the nearest wall or circle of the plan: how far a map is off."""
    points = np.asarray(points, dtype=np.float64)[:, :2]
    best, _ = nearest_segment(points, plan.segments)
    for cx, cy, r in plan.circles:
        best = np.minimum(best, np.abs(np.linalg.norm(points - (cx, cy), axis=1) - r))
    return best
