"""Patchwork++ (Lee et al. 2022, the `pypatchworkpp` package) as the state-of-the-art ground
remover, so that users can compare our RANSAC against it. An optional extra:
`pip install solarslam[patchwork]`."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from frontends.base import Filter, FilterConfig
from slam.errors import SlamError
from slam.io.records import Scan


class PatchworkConfig(FilterConfig):
    sensor_height: float = Field(1.0, gt=0, description="m, sensor above the ground")
    max_range: float = Field(80.0, gt=0, description="m, farthest ground considered")
    min_range: float = Field(1.0, ge=0, description="m, nearest ground considered")


class Patchwork(Filter):
    """Removes the ground found by Patchwork++."""

    name = "patchwork"
    Config = PatchworkConfig
    stateful = True  # Patchwork++ adapts its thresholds from scan to scan

    def __init__(self, config: PatchworkConfig | None = None) -> None:
        super().__init__(config)
        try:
            import pypatchworkpp
        except ImportError as exc:
            raise SlamError(
                "filter 'patchwork' needs the optional extra: pip install 'solarslam[patchwork]'"
            ) from exc
        params = pypatchworkpp.Parameters()
        params.sensor_height = self.config.sensor_height
        params.max_range = self.config.max_range
        params.min_range = self.config.min_range
        params.verbose = False
        self._make = lambda: pypatchworkpp.patchworkpp(params)
        self._pp = self._make()

    def reset(self) -> None:
        self._pp = self._make()

    def keep(self, scan: Scan) -> np.ndarray:
        intensity = scan.intensity if scan.intensity is not None else np.zeros(len(scan))
        cloud = np.c_[scan.points, intensity].astype(np.float64)
        self._pp.estimateGround(cloud)
        keep = np.ones(len(scan), bool)
        keep[np.asarray(self._pp.getGroundIndices(), dtype=np.int64)] = False
        return keep
