"""`map.json`: what a reader of `map.ply` needs to place it, the frame, the ENU origin it is local
to and the voxel size it was thinned to, kept beside the cloud rather than inside it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from slam.io.atomic import atomic_path


def write_map_json(
    path: Path,
    *,
    frame: str,
    origin: tuple[float, float, float] | None,
    voxel_size: float,
    points: np.ndarray,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write the description of the map `points` (N, 3, local frame); `origin` is the ENU origin's
    (latitude, longitude, altitude) in degrees and metres, None when the run had no GNSS."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    content: dict[str, Any] = {
        "frame": frame,
        "origin": None
        if origin is None
        else dict(zip(("latitude", "longitude", "altitude"), map(float, origin), strict=True)),
        "voxel_size": float(voxel_size),
        "points": len(points),
        "bounds": None
        if len(points) == 0
        else {"min": points.min(axis=0).tolist(), "max": points.max(axis=0).tolist()},
        "units": "m",
        "ply": "map.ply",
        **(extra or {}),
    }
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(content, indent=2) + "\n")
