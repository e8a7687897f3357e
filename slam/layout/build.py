"""The as-built layout from a classified map: what `slam export` calls."""

from __future__ import annotations

import numpy as np

from slam.layout.features import GroundHeight, Layout
from slam.layout.pole_fit import PoleFitOptions, fit_poles
from slam.layout.row_lines import name_poles, name_tables
from slam.layout.table_fit import TableFitOptions, fit_tables


def build_layout(
    points: np.ndarray,
    panel: np.ndarray,
    pole: np.ndarray,
    z_ground: GroundHeight,
    tables: TableFitOptions | None = None,
    poles: PoleFitOptions | None = None,
    seed: int = 0,
) -> Layout:
    """Tables, poles and row lines from map points (N, 3, local ENU m), the masks (N,) of its
    panel and pole points, and the ground height z_ground(x, y) (vectorised)."""
    points = np.asarray(points, dtype=np.float64)
    found = fit_tables(points[np.asarray(panel, bool)], z_ground, tables, seed)
    rows = name_tables(found)
    standing = fit_poles(points[np.asarray(pole, bool)], z_ground, found, poles)
    name_poles(standing, found)
    return Layout(found, standing, rows)
