"""`map_topdown.png`, the thesis' Fig. 4.1: the map's intensity from above with the trajectory over
it, the picture that shows whether rows come out straight and parallel and passes line up. The map
may come in chunks, read more than once, so that a map larger than memory is drawn."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from slam.outputs.ground_grid import PICTURE_DPI, PICTURE_INCHES, GroundGrid
from slam.outputs.map_json import MapExtent

# Cells per side at most: the picture's pixels along its longer side. Finer cells would not show
# (each pixel would show one of them, the others dropped), and drawing costs about 60 bytes a cell.
MAX_CELLS = round(PICTURE_INCHES * PICTURE_DPI)
# The grid spans the points' range without its farthest strays, which would otherwise set its size.
STRAYS = 1e-4
# The range is found on a histogram of this many bins per axis: within 1/BINS of the extent.
BINS = 1 << 16

Chunks = Callable[[], Iterable[tuple[np.ndarray, np.ndarray | None]]]  # (points, intensity)


def render_topdown(
    path: Path,
    chunks: Chunks,
    trajectory_xy: np.ndarray,
    *,
    title: str,
    cell: float = 0.1,
    extra_tracks: dict[str, np.ndarray] | None = None,
    links: dict[str, np.ndarray] | None = None,
) -> None:
    """Write the picture of the map given by `chunks()` (an iterable of (points (N, 3, local
    frame), intensity or None), called three times: the extent, the bulk without strays, the
    cells) with mean intensity per `cell` (m, enlarged on a large map), or mean height where
    there is no intensity; `trajectory_xy` (M, 2) and the optional `extra_tracks` (name to
    (K, 2), e.g. "reference", "odometry") over it, and `links` (name to (K, 2, 2) segments:
    "loop closure", "rejected closure")."""
    trajectory_xy = np.asarray(trajectory_xy, dtype=np.float64).reshape(-1, 2)
    found = _bulk_range(chunks)
    if found is None:
        lo = hi = trajectory_xy.min(axis=0) if len(trajectory_xy) else np.zeros(2)
    else:
        lo, hi = found
    cell = max(cell, float((hi - lo).max()) / MAX_CELLS)
    grid = GroundGrid((lo[0], hi[0] + cell), (lo[1], hi[1] + cell), cell)
    for points, intensity in chunks():
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        grid.add(points[:, :2], points[:, 2] if intensity is None else intensity)
    grid.save_picture(
        path,
        trajectory_xy,
        title=title,
        track_label="trajectory",
        extra_tracks=extra_tracks,
        links=links,
    )


def _bulk_range(chunks: Chunks) -> tuple[np.ndarray, np.ndarray] | None:
    """The x, y range of the points without the farthest STRAYS of them (half each side), to a
    BINS-th of the extent; None without points."""
    extent = MapExtent()
    for points, _ in chunks():
        extent.add(points)
    count, lower, upper = extent.count, extent.lower[:2], extent.upper[:2]
    if count == 0:
        return None
    width = np.maximum(upper - lower, 1e-9) / BINS
    histogram = np.zeros((2, BINS), np.int64)
    for points, _ in chunks():
        xy = np.asarray(points, dtype=np.float64).reshape(-1, 3)[:, :2]
        bins = np.clip(((xy - lower) / width).astype(np.int64), 0, BINS - 1)
        for d in range(2):
            histogram[d] += np.bincount(bins[:, d], minlength=BINS)
    cumulative = np.cumsum(histogram, axis=1)
    rank = STRAYS / 2 * (count - 1)
    first = np.array([np.searchsorted(c, rank, side="right") for c in cumulative])
    last = np.array([np.searchsorted(c, count - 1 - rank, side="right") for c in cumulative])
    return lower + first * width, np.minimum(lower + (last + 1) * width, upper)
