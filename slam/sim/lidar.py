"""A spinning LiDAR after the Ouster OS1-64: every column cast from the pose at its own time."""

from __future__ import annotations

import numpy as np

from slam.sim.config import LidarConfig
from slam.sim.raycast import cast
from slam.sim.scene import DYNAMIC, FENCE, GROUND, NONE, PANEL, POLE, RAIL, VEGETATION, Scene
from slam.sim.trajectory import Trajectory

# The ouster-ros point layout (48 bytes): what the real driver publishes.
OUSTER_POINT = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "t", "reflectivity", "ring", "ambient", "range"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u4", "<u2", "<u2", "<u2", "<u4"],
        "offsets": [0, 4, 8, 16, 20, 24, 26, 28, 32],
        "itemsize": 48,
    }
)

# Reflectivity (0-255) by class: soil, vegetation (bright in the NIR), glass, steel, fence wire,
# clothing and paint.
REFLECTIVITY = {
    NONE: 0.0,
    GROUND: 28.0,
    VEGETATION: 70.0,
    PANEL: 12.0,
    POLE: 150.0,
    RAIL: 130.0,
    FENCE: 90.0,
    DYNAMIC: 60.0,
}


class Lidar:
    """Sweeps of `beams × columns` rays; column j fires at `j / columns` of the sweep period."""

    def __init__(self, config: LidarConfig) -> None:
        self.config = config
        c = config
        self.period = 1.0 / c.rate_hz
        elevation = np.deg2rad(np.linspace(c.fov_up_deg, c.fov_down_deg, c.beams))
        # Clockwise from behind, as the sensor spins seen from above.
        azimuth = np.pi - 2 * np.pi * np.arange(c.columns) / c.columns
        el, az = elevation[:, None], azimuth[None, :]
        self.directions = np.stack(
            np.broadcast_arrays(np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)),
            axis=-1,
        )  # (beams, columns, 3), unit vectors in the sensor frame
        self.column_offsets = np.arange(c.columns) * (self.period / c.columns)
        self._lut = np.array([REFLECTIVITY[k] for k in range(len(REFLECTIVITY))])

    def sweep(
        self, scene: Scene, trajectory: Trajectory, start: float, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """One organized cloud (beams × columns, row-major by beam) and the class of every point."""
        c = self.config
        times = start + self.column_offsets
        rot = trajectory.rotation(times).as_matrix()  # (columns, 3, 3)
        pos = trajectory.position(times)  # (columns, 3)
        world = np.einsum("cij,bcj->bci", rot, self.directions).reshape(-1, 3)
        column = np.tile(np.arange(c.columns), c.beams)
        hits = cast(
            scene, pos, column, world, start + self.period / 2, rng, c.max_range, origin_times=times
        )
        rng_noise = rng.normal(0.0, c.range_noise, hits.t.size)
        r = hits.t + rng_noise
        reflect = self._lut[hits.cls] * (0.75 + 0.5 * rng.random(hits.t.size))
        # Glass returns strongly only near normal incidence.
        glass = hits.cls == PANEL
        reflect[glass] += 140.0 * hits.cos_inc[glass] ** 30
        lost = (rng.random(r.size) < c.dropout) | (r < c.min_range) | ~np.isfinite(r)
        lost |= r > c.max_range * np.clip(reflect / 40.0, 0.25, 1.0)  # dark targets fade out sooner
        cls = hits.cls.copy()
        cls[lost] = NONE
        r[lost] = 0.0
        points = np.zeros(r.size, OUSTER_POINT)
        d = self.directions.reshape(-1, 3)
        points["x"], points["y"], points["z"] = (d * r[:, None]).T
        signal = reflect * np.maximum(hits.cos_inc, 0.05) * 4000.0 / np.maximum(r, 1.0) ** 2
        points["intensity"] = np.where(lost, 0.0, signal)
        points["t"] = np.tile(np.round(self.column_offsets * 1e9).astype(np.uint32), c.beams)
        points["reflectivity"] = np.where(lost, 0, np.clip(reflect, 0, 255)).astype(np.uint16)
        points["ring"] = np.repeat(np.arange(c.beams, dtype=np.uint16), c.columns)
        points["ambient"] = rng.integers(0, 40, r.size).astype(np.uint16)
        points["range"] = np.round(r * 1000).astype(np.uint32)
        return points, cls
