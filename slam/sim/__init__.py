"""Solar-park simulator: bags with a known truth (trajectory, per-point classes, GNSS quality)."""

from slam.sim.config import SimConfig
from slam.sim.simulation import SimulationResult, simulate

__all__ = ["SimConfig", "SimulationResult", "simulate"]
