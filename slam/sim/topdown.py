"""A top-down reflectivity map of the simulated returns, placed with the true poses: the picture
that shows at a glance what the sensor saw (panels dark, poles and rails bright, vegetation grey)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.outputs.ground_grid import GroundGrid
from slam.sim.trajectory import Trajectory


class TopDownMap(GroundGrid):
    """Mean reflectivity per cell of a ground grid, accumulated sweep by sweep."""

    def add_sweep(
        self, points: np.ndarray, trajectory: Trajectory, start: float, period: float
    ) -> None:
        """Place one cloud (sensor frame, Ouster layout) with the pose at each point's column time."""
        hit = points["range"] > 0
        p = points[hit]
        t = start + p["t"] * 1e-9
        columns, inverse = np.unique(t, return_inverse=True)
        rot = trajectory.rotation(columns).as_matrix()[inverse]
        xyz = np.c_[p["x"], p["y"], p["z"]].astype(np.float64)
        world = np.einsum("nij,nj->ni", rot, xyz) + trajectory.position(columns)[inverse]
        self.add(world[:, :2], p["reflectivity"])

    def render(self, path: Path, trajectory: Trajectory, duration: float) -> None:
        """Write the picture with the true trajectory of the whole run over it."""
        self.save_picture(
            path,
            trajectory.position(np.linspace(0, duration, 2000)),
            title="Simulated returns from above (mean reflectivity, true poses)",
            track_label="true trajectory",
            value_range=(0, 180),
        )
