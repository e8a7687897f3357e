"""Simulators with a known truth: the solar park (bags with their trajectory, per-point classes
and GNSS quality) and, in `slam.sim.planar`, 2D floor plans.

The names below load on first use: a sweep worker process imports only the LiDAR model, not the
bag writer, plots and truth files behind `simulate`.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SimConfig": "slam.sim.config",
    "SimulationResult": "slam.sim.simulation",
    "simulate": "slam.sim.simulation",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'slam.sim' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
