"""Circles through 2D points: the algebraic (Kasa) fit to start, then geometric Gauss-Newton, which
stays unbiased on the short arcs that a scanner sees of a round object."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Circle:
    centre: np.ndarray  # (2,)
    radius: float
    rmse: float  # of the points' distances to the circle
    points: int


def kasa_fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares on x² + y² + D x + E y + F = 0 (exact for points on a circle)."""
    x, y = points[:, 0], points[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    (d, e, f), *_ = np.linalg.lstsq(a, -(x * x + y * y), rcond=None)
    centre = np.array([-d / 2, -e / 2])
    return centre, float(np.sqrt(max(centre @ centre - f, 0.0)))


def fit_circle(
    points: np.ndarray,
    on_line: tuple[np.ndarray, np.ndarray] | None = None,
    iterations: int = 20,
) -> Circle | None:
    """The circle minimising the points' squared distances to it; None for fewer than 3 points
    or collinear ones. With `on_line` (a point and a unit direction), the centre is kept on that
    line: a half-cup on a wall has its centre on the wall, and two unknowns instead of three
    fit the short arc a scanner sees far better."""
    points = np.asarray(points, dtype=np.float64)[:, :2]
    if len(points) < 3:
        return None
    shift = points.mean(axis=0)  # conditioning
    p = points - shift
    centre, radius = kasa_fit(p)
    if not np.isfinite(radius) or radius <= 0:
        return None
    if on_line is not None:
        base, direction = np.asarray(on_line[0]) - shift, np.asarray(on_line[1])
        along = float((centre - base) @ direction)
        centre = base + along * direction
        radius = float(np.mean(np.linalg.norm(p - centre, axis=1)))
    for _ in range(iterations):
        diff = p - centre
        dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)
        residual = dist - radius
        d_centre = -diff / dist[:, None]
        if on_line is None:
            jac = np.column_stack([d_centre, -np.ones(len(p))])
        else:
            jac = np.column_stack([d_centre @ direction, -np.ones(len(p))])
        step, *_ = np.linalg.lstsq(jac, -residual, rcond=None)
        centre = centre + (step[:2] if on_line is None else step[0] * direction)
        radius += step[-1]
        if np.linalg.norm(step) < 1e-10:
            break
    residual = np.linalg.norm(p - centre, axis=1) - radius
    if not np.isfinite(radius) or radius <= 0:
        return None
    return Circle(centre + shift, float(radius), float(np.sqrt(np.mean(residual**2))), len(p))
