"""The as-built layout's share of an export: the panel and pole points gathered while the tiles
stream, each with the ground under it from its tile's model, and a thinned sample of the map to
draw the layout over. Panels and poles are a small part of a park's map; the rest is not kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from slam.export import classes as cls
from slam.layout.build import build_layout
from slam.layout.features import Layout
from slam.layout.georeference import Origin
from slam.layout.output import write_layout

PICTURE_POINTS = 1_000_000  # map points drawn under layout.png, at most


class LayoutPoints:
    def __init__(self, total: int) -> None:
        self._every = max(1, total // PICTURE_POINTS)
        self._structure: list[np.ndarray] = []  # (n, 5): x, y, z, ground z, class
        self._picture: list[np.ndarray] = []

    def add(self, points: np.ndarray, height: np.ndarray, classes: np.ndarray) -> None:
        """One tile's points (local frame), their heights above its ground and their classes."""
        keep = (classes == cls.PANEL) | (classes == cls.POLE)
        ground = points[keep, 2] - height[keep]
        self._structure.append(np.c_[points[keep], ground, classes[keep]])
        self._picture.append(points[:: self._every])

    def layout(self) -> Layout:
        """Tables, poles and rows; the ground at any x, y is that under the nearest gathered
        point (a pole's own foot, a table's own legs)."""
        gathered = np.concatenate(self._structure) if self._structure else np.zeros((0, 5))
        tree = cKDTree(gathered[:, :2]) if len(gathered) else None

        def z_ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
            if tree is None:
                return np.full(np.broadcast(x, y).shape, np.nan)
            _, nearest = tree.query(np.c_[np.ravel(x), np.ravel(y)])
            return gathered[nearest, 3].reshape(np.broadcast(x, y).shape)

        code = gathered[:, 4]
        return build_layout(gathered[:, :3], code == cls.PANEL, code == cls.POLE, z_ground)

    def write(self, out: Path, origin: Origin | None, crs: str | None, picture: bool) -> list[Path]:
        """layout.geojson, layout_utm.geojson (where georeferenced) and layout.png (if
        `picture`) in `out`."""
        under = np.concatenate(self._picture) if self._picture else None
        return write_layout(out, self.layout(), origin, crs, under, picture)
