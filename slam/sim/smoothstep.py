"""The quintic smoothstep: 0 to 1 with zero slope and curvature at both ends, so that motion built
from it (speed ramps, windows) keeps its velocity, acceleration and jerk continuous."""

from __future__ import annotations

import numpy as np


def smoothstep(u: np.ndarray) -> np.ndarray:
    """0 for u <= 0, 1 for u >= 1, 10u³ - 15u⁴ + 6u⁵ between."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def smoothstep_slope(u: np.ndarray) -> np.ndarray:
    """d smoothstep / du."""
    u = np.clip(u, 0.0, 1.0)
    return 30.0 * u**2 * (1.0 - u) ** 2


def smoothstep_integral(u: np.ndarray) -> np.ndarray:
    """The integral of smoothstep from 0 to u (1/2 at u = 1), for u in [0, 1]."""
    return u**4 * (2.5 - 3.0 * u + u**2)
