"""Simulators with a known truth: the solar park (bags with their trajectory, per-point classes
and GNSS quality) and, in `slam.sim.planar`, 2D floor plans.

The simulator is imported on first use of its names: `slam run` reads the small modules here
(a simulated bag's meta.json) and would otherwise load the whole simulator at start-up."""

from __future__ import annotations

from importlib import import_module
from typing import Any

_HOMES = {"SimConfig": "slam.sim.config", "SimulationResult": "slam.sim.simulation"}
_HOMES["simulate"] = _HOMES["SimulationResult"]
__all__ = ["SimConfig", "SimulationResult", "simulate"]


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'slam.sim' has no attribute {name!r}")
    return getattr(import_module(_HOMES[name]), name)
