"""A cloud with a spinning LiDAR's spacing, for filters that must not call far returns noise."""

from __future__ import annotations

import numpy as np


def lidar_walls(
    near: tuple[float, float] = (10.0, 20.0),
    far: tuple[float, float] = (40.0, 20.0),
    stray: int = 30,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 64 x 1024 sensor's returns on a wall ahead (distance m, azimuths within ± degrees), one
    behind, and `stray` single returns scattered in front of the near wall (dust); with the masks of the far wall's and the
    stray points."""
    near_wall = _wall(*near)
    far_wall = _wall(*far) * [-1, 1, 1]
    scattered = np.random.default_rng(0).uniform([2.0, -2.0, -1.0], [4.0, 2.0, 1.0], (stray, 3))
    n, f = len(near_wall), len(far_wall)
    is_far = np.r_[np.zeros(n, bool), np.ones(f, bool), np.zeros(stray, bool)]
    is_stray = np.r_[np.zeros(n + f, bool), np.ones(stray, bool)]
    return np.vstack([near_wall, far_wall, scattered]), is_far, is_stray


def _wall(distance: float, half_width_deg: float) -> np.ndarray:
    az = np.deg2rad(np.arange(-half_width_deg, half_width_deg, 360 / 1024))
    el = np.deg2rad(np.linspace(-16.6, 16.6, 64))
    a, e = (g.ravel() for g in np.meshgrid(az, el))
    rays = np.c_[np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    return rays * (distance / rays[:, :1])
