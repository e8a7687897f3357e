"""`map.json`: what a reader of `map.ply` needs to place it, the frame, the ENU origin it is local
to and the voxel size it was thinned to, kept beside the cloud rather than inside it."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slam.io.atomic import atomic_path


@dataclass
class MapExtent:
    """The count and bounds of a map, gathered chunk by chunk where the map is never whole."""

    count: int = 0
    lower: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    upper: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))

    @classmethod
    def of(cls, points: np.ndarray) -> MapExtent:
        extent = cls()
        extent.add(points)
        return extent

    def add(self, points: np.ndarray) -> None:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        self.count += len(points)
        if len(points):
            self.lower = np.minimum(self.lower, points.min(axis=0))
            self.upper = np.maximum(self.upper, points.max(axis=0))


def write_map_json(
    path: Path,
    *,
    frame: str,
    origin: tuple[float, float, float] | None,
    voxel_size: float,
    points: np.ndarray | MapExtent,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write the description of the map `points` (N, 3, local frame, or their `MapExtent`);
    `origin` is the ENU origin's (latitude, longitude, altitude) in degrees and metres, None when
    the run had no GNSS."""
    extent = points if isinstance(points, MapExtent) else MapExtent.of(points)
    content: dict[str, Any] = {
        "frame": frame,
        "origin": None
        if origin is None
        else dict(zip(("latitude", "longitude", "altitude"), map(float, origin), strict=True)),
        "voxel_size": float(voxel_size),
        "points": extent.count,
        "bounds": None
        if extent.count == 0
        else {"min": extent.lower.tolist(), "max": extent.upper.tolist()},
        "units": "m",
        "ply": "map.ply",
        **(extra or {}),
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(content, indent=2) + "\n")
