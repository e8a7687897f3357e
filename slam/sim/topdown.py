"""A top-down reflectivity map of the simulated returns, placed with the true poses: the picture
that shows at a glance what the sensor saw (panels dark, poles and rails bright, vegetation grey)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.outputs.ground_grid import GroundGrid
from slam.sim.trajectory import Trajectory

BATCH_POINTS = 2_000_000  # returns held before they go into the grid (each add touches every cell)


class TopDownMap(GroundGrid):
    """Mean reflectivity per cell of a ground grid, accumulated sweep by sweep.

    The returns are gathered over many sweeps and added to the grid together: one add costs a pass
    over the whole grid, more than placing one sweep's returns.
    """

    def __init__(
        self,
        x_range: tuple[float, float],
        y_range: tuple[float, float],
        columns: int,
        cell: float = 0.1,
    ) -> None:
        super().__init__(x_range, y_range, cell)
        self.columns = columns  # of the organized clouds it is given
        self._xy: list[np.ndarray] = []
        self._values: list[np.ndarray] = []
        self._held = 0

    def add_sweep(
        self, points: np.ndarray, trajectory: Trajectory, start: float, period: float
    ) -> None:
        """Place one organized cloud (sensor frame, Ouster layout, row-major by beam, `columns`
        per beam) with the pose at each column's firing time."""
        columns = self.columns
        times = start + np.arange(columns) * (period / columns)
        rot = trajectory.rotation(times).as_matrix()  # (columns, 3, 3)
        xyz = np.stack([points["x"], points["y"], points["z"]], axis=-1).astype(np.float64)
        world = np.einsum("cij,bcj->bci", rot[:, :2], xyz.reshape(-1, columns, 3))
        world += trajectory.position(times)[None, :, :2]
        hit = points["range"] > 0
        self._xy.append(world.reshape(-1, 2)[hit])
        self._values.append(points["reflectivity"][hit])
        self._held += int(hit.sum())
        if self._held >= BATCH_POINTS:
            self._flush()

    def _flush(self) -> None:
        if self._xy:
            self.add(np.concatenate(self._xy), np.concatenate(self._values))
        self._xy, self._values, self._held = [], [], 0

    def render(self, path: Path, trajectory: Trajectory, duration: float) -> None:
        """Write the picture with the true trajectory of the whole run over it."""
        self._flush()
        self.save_picture(
            path,
            trajectory.position(np.linspace(0, duration, 2000)),
            title="Simulated returns from above (mean reflectivity, true poses)",
            track_label="true trajectory",
            value_range=(0, 180),
        )
