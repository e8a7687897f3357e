"""What a pre-filter is: a small class with a pydantic config and a pure call on a scan.

`keep = f(scan)` returns a boolean mask over the scan's points. A filter does no I/O (but for the
oracle `labels`, which reads its labels file once, when built) and keeps no state across scans,
unless it says so with `stateful = True` (e.g. a ground model tracked over time).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from slam.io.records import Scan


class FilterConfig(BaseModel):
    """Base of every filter's config: unknown keys are rejected."""

    model_config = ConfigDict(extra="forbid")


class Filter:
    """Subclass with `name`, `Config` and `keep(scan)`."""

    name: ClassVar[str]
    Config: ClassVar[type[FilterConfig]] = FilterConfig
    stateful: ClassVar[bool] = False

    def __init__(self, config: FilterConfig | None = None) -> None:
        self.config = config if config is not None else self.Config()

    def keep(self, scan: Scan) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, scan: Scan) -> np.ndarray:
        mask = np.asarray(self.keep(scan), dtype=bool)
        if mask.shape != (len(scan),):
            raise ValueError(
                f"filter {self.name}: mask of shape {mask.shape} for {len(scan)} points"
            )
        return mask

    def reset(self) -> None:
        """Forget state between recordings (stateful filters override this)."""


def subset_scan(scan: Scan, keep: np.ndarray) -> Scan:
    """The scan with only the kept points (every per-point field follows)."""

    def pick(values: np.ndarray | None) -> np.ndarray | None:
        return None if values is None else values[keep]

    return Scan(
        stamp=scan.stamp,
        points=scan.points[keep],
        frame_id=scan.frame_id,
        intensity=pick(scan.intensity),
        ring=pick(scan.ring),
        time=pick(scan.time),
        sweep_start=scan.sweep_start,
        topic=scan.topic,
        source_index=pick(scan.source_index),
        gravity=scan.gravity,
    )
