"""Density noise removal with DBSCAN semantics (the 2D-mapping study: eps 0.3 m, 10 samples)."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from frontends.base import Filter, FilterConfig
from frontends.clustering import cluster_scores, dbscan_labels, dbscan_noise
from slam.io.records import Scan


class DbscanConfig(FilterConfig):
    eps: float = Field(0.3, gt=0, description="m, neighbourhood radius")
    eps_per_m: float = Field(
        0.0,
        ge=0,
        description="eps grows to this times the range where that is larger, in doubling "
        "steps (a 3D LiDAR's returns spread with range); 0 = a fixed eps, as the 2D study",
    )
    min_samples: int = Field(
        10, ge=1, description="points (itself included) that make a point core"
    )


class Dbscan(Filter):
    """Drops DBSCAN's noise points (neither core nor within eps of a core point)."""

    name = "dbscan"
    Config = DbscanConfig

    def keep(self, scan: Scan) -> np.ndarray:
        c: DbscanConfig = self.config
        return ~dbscan_noise(scan.points, c.eps, c.min_samples, c.eps_per_m)

    def scores(self, points: np.ndarray) -> dict[str, float | int]:
        """Silhouette, Calinski-Harabasz and Davies-Bouldin of the clustering of a scan or a map
        (with the fixed eps, as the study scored its maps)."""
        c: DbscanConfig = self.config
        return cluster_scores(points, dbscan_labels(points, c.eps, c.min_samples))
