"""The oracle filter: drops the points of the classes the simulator says they belong to.

A preset's cost against `none` is read next to it: what removing exactly the ground (or the
vegetation) costs the mapper is what a filter aiming at that class costs when it does its job
perfectly; what the preset costs beyond it is the filter's own error.
It reads the simulation's labels.npz once, when built (the one filter that touches a file), and
holds it: one byte per beam and column of every scan (134 MB for bench_run's 205 s serpentine).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field

from frontends.base import Filter, FilterConfig
from frontends.class_labels import simulator_labels
from slam.errors import SlamError
from slam.io.records import Scan


class SimulatorLabelsConfig(FilterConfig):
    file: Path = Field(description="the simulation's labels.npz (beside its run.bag)")
    drop: list[str] = Field(min_length=1, description="classes removed, e.g. [ground]")
    tolerance: float = Field(1e-3, gt=0, description="s: a scan's stamp to its labels' stamp")


class SimulatorLabels(Filter):
    """Keeps every point whose simulated class is not in `drop`."""

    name = "labels"
    Config = SimulatorLabelsConfig

    def __init__(self, config: SimulatorLabelsConfig | None = None) -> None:
        super().__init__(config)
        c: SimulatorLabelsConfig = self.config
        self._table, names, self._stamps = simulator_labels(c.file)
        unknown = [n for n in c.drop if n not in names]
        if unknown:
            raise SlamError(
                f"filter 'labels': {c.file}: no class {', '.join(unknown)} "
                f"(classes: {', '.join(names)})"
            )
        self._drop = np.array([names.index(n) for n in c.drop], np.uint8)

    def keep(self, scan: Scan) -> np.ndarray:
        c: SimulatorLabelsConfig = self.config
        k = int(np.argmin(np.abs(self._stamps - scan.stamp)))
        if abs(self._stamps[k] - scan.stamp) > c.tolerance:
            raise SlamError(
                f"filter 'labels': {c.file}: no labels for the scan at {scan.stamp:.6f}"
            )
        if scan.source_index is None:
            raise SlamError(
                f"filter 'labels': the scan at {scan.stamp:.6f} does not say where its points "
                "were in the cloud (source_index)"
            )
        return ~np.isin(self._table[k][scan.source_index], self._drop)
