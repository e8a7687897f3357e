"""Simulators with a known truth: the solar park (bags with their trajectory, per-point classes
and GNSS quality) and, in `slam.sim.planar`, 2D floor plans."""

from slam.sim.config import SimConfig
from slam.sim.simulation import SimulationResult, simulate

__all__ = ["SimConfig", "SimulationResult", "simulate"]
