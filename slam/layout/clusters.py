"""Points grouped by where they stand: connected cells of a level grid."""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def grid_clusters(xy: np.ndarray, cell: float, min_per_cell: int = 1) -> np.ndarray:
    """Cluster label per point (-1: in a cell with fewer than `min_per_cell` points): cells that
    touch (sides or corners) share a label."""
    if len(xy) == 0:
        return np.zeros(0, np.int64)
    ij = np.floor(xy / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    counts = np.zeros(ij.max(axis=0) + 1, np.int32)
    np.add.at(counts, (ij[:, 0], ij[:, 1]), 1)
    labels, _ = ndimage.label(counts >= min_per_cell, structure=np.ones((3, 3), bool))
    return labels[ij[:, 0], ij[:, 1]].astype(np.int64) - 1
