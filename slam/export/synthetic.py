"""A synthetic park map with known classes, as a voxelised map holds it (about one point per
0.1 m): sloped ground, grass, and rows of tilted panel tables on poles. For the tests and the
export's memory benchmark."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.export import classes as cls

TILT = np.deg2rad(25.0)
PANEL_WIDTH = 2.0  # m along the slope
LOW_EDGE = 0.8  # m above the ground
TABLE_LENGTH = 12.0  # m along x
POLE_PITCH = 4.0  # m


@dataclass
class SyntheticMap:
    points: np.ndarray  # (N, 3) local frame
    truth: np.ndarray  # (N,) class each point was made as
    intensity: np.ndarray  # (N,)
    slope: float  # ground rise per metre of x

    def ground_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.slope * np.asarray(x) + 0.0 * np.asarray(y)


def synthetic_park(
    size: tuple[float, float] = (30.0, 20.0),
    rows: int = 2,
    row_pitch: float = 8.0,
    grass_height: float = 0.6,
    slope: float = 0.03,
    spacing: float = 0.1,
    seed: int = 0,
) -> SyntheticMap:
    """Ground over `size` (m) from the origin, grass on half of it (heights up to
    `grass_height`), and `rows` rows of one table each, starting 5 m in from the west edge."""
    rng = np.random.default_rng(seed)
    parts: list[tuple[np.ndarray, int]] = []
    gx, gy = np.meshgrid(np.arange(0, size[0], spacing), np.arange(0, size[1], spacing))
    gx, gy = gx.ravel(), gy.ravel()
    parts.append((np.c_[gx, gy, slope * gx + rng.normal(0, 0.01, gx.size)], cls.GROUND))
    grassy = gx < size[0] / 2
    for _ in range(3):  # a few stalks per ground cell
        h = rng.uniform(0.12, grass_height, grassy.sum())
        xy = np.c_[gx[grassy], gy[grassy]] + rng.uniform(-0.05, 0.05, (grassy.sum(), 2))
        grass = np.c_[xy, slope * xy[:, 0] + h]
        kind = np.where(h < cls.LOW_VEGETATION_TOP, cls.LOW_VEGETATION, cls.MEDIUM_VEGETATION)
        for k in (cls.LOW_VEGETATION, cls.MEDIUM_VEGETATION):
            parts.append((grass[kind == k], k))
    for r in range(rows):
        y0 = 4.0 + r * row_pitch  # the panel's low (south) edge
        u, s = np.meshgrid(
            np.arange(5.0, 5.0 + TABLE_LENGTH, spacing), np.arange(0, PANEL_WIDTH, spacing)
        )
        u, s = u.ravel(), s.ravel()
        panel = np.c_[u, y0 + s * np.cos(TILT), slope * u + LOW_EDGE + s * np.sin(TILT)]
        parts.append((panel + rng.normal(0, 0.005, panel.shape), cls.PANEL))
        for px in np.arange(5.0 + 1.0, 5.0 + TABLE_LENGTH, POLE_PITCH):
            for s_pole in (0.3, PANEL_WIDTH - 0.3):  # two poles under each cross-section
                py = y0 + s_pole * np.cos(TILT)
                top = LOW_EDGE + s_pole * np.sin(TILT) - 0.05
                h = np.arange(0.2, top, spacing / 2)
                pole = np.c_[np.full(h.size, px), np.full(h.size, py), slope * px + h]
                parts.append((pole + rng.normal(0, 0.005, pole.shape), cls.POLE))
    points = np.concatenate([p for p, _ in parts])
    truth = np.concatenate([np.full(len(p), k, np.uint8) for p, k in parts])
    # as a sensor sees them: dark glass, bright galvanised poles
    intensity = np.select(
        [truth == cls.PANEL, truth == cls.POLE, truth == cls.GROUND], [20.0, 150.0, 80.0], 50.0
    )
    return SyntheticMap(points, truth, intensity + rng.normal(0, 2, len(points)), slope)
