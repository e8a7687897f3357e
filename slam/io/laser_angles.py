"""A LaserScan's angles checked against its number of ranges: with a wrong angle_increment every
ray is placed at a wrong bearing, and the map comes out bent without any other sign."""

from __future__ import annotations

import math
from typing import Any

from slam.errors import SlamError

# Drivers put angle_max at the last ray (n - 1 increments from angle_min) or one increment past it
# (n: a full turn, or n = ceil(span / increment)); half an increment either side absorbs rounding.
SLACK = 0.5  # increments


def check_laser_angles(msg: Any, where: str) -> None:
    """Raise unless angle_max - angle_min spans n - 1 to n angle_increments for n ranges."""
    n = len(msg.ranges)
    if n < 2:
        return
    low, high, step = float(msg.angle_min), float(msg.angle_max), float(msg.angle_increment)
    steps = (high - low) / step if step != 0 and math.isfinite(step) else math.nan
    if not n - 1 - SLACK <= steps <= n + SLACK:
        raise SlamError(
            f"{where}: angle_increment {step:.6g} contradicts angle_min {low:.6g} and "
            f"angle_max {high:.6g} for {n} ranges (the span holds {steps:.1f} increments, "
            f"not {n - 1} or {n})"
        )
