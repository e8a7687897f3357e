"""A synthetic classified map: tables and poles with noise on a sloping ground, and clutter."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TILT = np.deg2rad(25.0)
GRADE = 0.05  # along x
SLOPE_Y = 0.03


def ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return GRADE * np.asarray(x) + SLOPE_Y * np.asarray(y)


@dataclass
class SyntheticPark:
    """Rows of tables along x at y = 0, 4.5, ...; the true corners, pole feet and heights."""

    points: np.ndarray
    panel: np.ndarray
    pole: np.ndarray
    corners: list[np.ndarray] = field(default_factory=list)
    feet: list[np.ndarray] = field(default_factory=list)
    heights: list[float] = field(default_factory=list)


def synthetic_park(
    rows: int = 2,
    tables: int = 3,
    noise: float = 0.02,
    gap: float = 0.6,
    clutter: int = 300,
    seed: int = 1,
    skip: tuple[int, int] | None = None,
) -> SyntheticPark:
    """`skip` = (row, table): that table's panel points are left out but for a few strays."""
    rng = np.random.default_rng(seed)
    length, width, low_edge = 12.0, 2.0, 0.8
    half = width * np.cos(TILT) / 2
    pts, panel, pole = [], [], []
    park = SyntheticPark(np.zeros((0, 3)), np.zeros(0, bool), np.zeros(0, bool))
    for r in range(rows):
        yc = 4.5 * r
        for k in range(tables):
            x0 = k * (length + gap)
            x1 = x0 + length
            y_low = yc - half

            def panel_z(x, y, x0=x0, y_low=y_low, yc=yc):
                return ground(x, yc) + low_edge + (y - y_low) * np.tan(TILT)

            cx = np.array([x0, x1, x1, x0])
            cy = np.array([y_low, y_low, yc + half, yc + half])
            park.corners.append(np.c_[cx, cy, panel_z(cx, cy)])
            # cell centres of a 0.1 m by 0.09 m lattice (as a voxel map samples a surface)
            along = x0 + 0.05 + 0.1 * np.arange(round(length / 0.1))
            across = yc - half + 0.045 + 0.09 * np.arange(round(2 * half / 0.09))
            gx, gy = np.meshgrid(along, across)
            gx, gy = gx.ravel(), gy.ravel()
            if skip == (r, k):
                keep = rng.random(gx.size) < 0.01
                gx, gy = gx[keep], gy[keep]
            p = np.c_[gx, gy, panel_z(gx, gy)] + rng.normal(0, noise, (gx.size, 3))
            pts.append(p), panel.append(np.ones(len(p), bool)), pole.append(np.zeros(len(p), bool))
            for line in (-0.6 * half, 0.6 * half):
                for px in np.linspace(x0 + 0.3, x1 - 0.3, 4):
                    py = yc + line
                    foot = float(ground(px, py))
                    top = float(panel_z(px, py)) - 0.05
                    z = np.linspace(foot + 0.3, top, 8)  # the bottom hidden in the grass
                    a = rng.uniform(0, 2 * np.pi, z.size)
                    p = np.c_[px + 0.025 * np.cos(a), py + 0.025 * np.sin(a), z]
                    p += rng.normal(0, noise / 2, p.shape)
                    pts.append(p), panel.append(np.zeros(len(p), bool))
                    pole.append(np.ones(len(p), bool))
                    park.feet.append(np.array([px, py, foot])), park.heights.append(top - foot)
    # clutter: misclassified vegetation, half called panel, half pole, scattered over the park
    c = np.c_[
        rng.uniform(-2, tables * 12.6, clutter),
        rng.uniform(-3, 4.5 * rows, clutter),
        rng.uniform(0, 1.2, clutter),
    ]
    (
        pts.append(c),
        panel.append(np.arange(clutter) % 2 == 0),
        pole.append(np.arange(clutter) % 2 == 1),
    )
    park.points, park.panel, park.pole = np.vstack(pts), np.concatenate(panel), np.concatenate(pole)
    return park
