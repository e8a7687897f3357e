"""`map_topdown.png`, the thesis' Fig. 4.1: the map's intensity from above with the trajectory over
it, the picture that shows whether rows come out straight and parallel and passes line up."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.outputs.ground_grid import GroundGrid

# Cells per side at most: about 1.5 times the picture's pixels (12 in at 110 dpi); finer cells would
# not show, and would cost memory on a large park.
MAX_CELLS = 2048
# The grid spans the points' range without its farthest strays, which would otherwise set its size.
STRAYS = 1e-4


def render_topdown(
    path: Path,
    points: np.ndarray,
    intensity: np.ndarray | None,
    trajectory_xy: np.ndarray,
    *,
    title: str,
    cell: float = 0.1,
    extra_tracks: dict[str, np.ndarray] | None = None,
    links: dict[str, np.ndarray] | None = None,
) -> None:
    """Write the picture of `points` (N, 3, local frame) with mean `intensity` per `cell` (m,
    enlarged on a large map), or mean height where there is no intensity; `trajectory_xy` (M, 2)
    and the optional `extra_tracks` (name to (K, 2), e.g. "reference", "odometry") over it, and
    `links` (name to (K, 2, 2) segments: "loop closure", "rejected closure")."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    trajectory_xy = np.asarray(trajectory_xy, dtype=np.float64).reshape(-1, 2)
    xy = points[:, :2]
    if len(xy):
        lo, hi = np.quantile(xy, [STRAYS / 2, 1 - STRAYS / 2], axis=0)
    else:
        lo = hi = trajectory_xy.min(axis=0) if len(trajectory_xy) else np.zeros(2)
    cell = max(cell, float((hi - lo).max()) / MAX_CELLS)
    grid = GroundGrid((lo[0], hi[0] + cell), (lo[1], hi[1] + cell), cell)
    grid.add(xy, points[:, 2] if intensity is None else intensity)
    grid.save_picture(
        path,
        trajectory_xy,
        title=title,
        track_label="trajectory",
        extra_tracks=extra_tracks,
        links=links,
    )
