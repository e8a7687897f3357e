"""Why scans go unused in the streaming pass, so that a run left with fewer than two usable scans
says which were dropped and for what (an input whose every point lies under `min_range` would
otherwise "map" its scans into an empty map and a trajectory that does not move)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.config.odometry import OdometryConfig
from slam.errors import SlamError


class RangeSpan:
    """The nearest and farthest point of the scans that had too few points in range: what they
    hold, for the message that says the range window missed them."""

    def __init__(self) -> None:
        self.nearest = np.inf
        self.farthest = 0.0

    def add(self, points: np.ndarray) -> None:
        if len(points):
            ranges = np.linalg.norm(points, axis=1)
            self.nearest = min(self.nearest, float(ranges.min()))
            self.farthest = max(self.farthest, float(ranges.max()))

    def __str__(self) -> str:
        if self.farthest == 0.0:
            return "no points"
        return f"their points lie at {self.nearest:.3g}-{self.farthest:.3g} m"


def out_of_range_reason(config: OdometryConfig) -> str:
    return (
        f"fewer than {config.advanced.min_points} points within odometry.min_range "
        f"{config.min_range:g} m .. max_range {config.max_range:g} m"
    )


def too_few_scans(
    path: Path, counts: dict[str, int], span: RangeSpan, config: OdometryConfig, filtered: bool
) -> SlamError:
    """The error for a pass left with fewer than two usable scans, naming every reason."""
    read = counts["scans"]
    if read == 0:
        return SlamError(f"{path}: no scan was read")
    if counts["out_of_range_scans"] == read:
        return SlamError(
            f"{path}: every one of {read} scans has {out_of_range_reason(config)} ({span})"
        )
    after = " after the filters" if filtered else ""
    reasons = [
        (counts["empty_scans"], f"with fewer than {config.advanced.min_points} points{after}"),
        (counts["out_of_range_scans"], f"with {out_of_range_reason(config)} ({span})"),
        (
            counts["out_of_order_scans"],
            "stamped at or before the scan before them (input.stamp_source: record stamps "
            "them with the bag's record time)",
        ),
    ]
    why = "; ".join(f"{n} {reason}" for n, reason in reasons if n)
    return SlamError(f"{path}: fewer than two usable scans of {read} read: {why}")
