"""A cloud with a spinning LiDAR's spacing, for filters that must not call far returns noise."""

from __future__ import annotations

import numpy as np

ELEVATIONS = np.deg2rad(np.linspace(-16.6, 16.6, 64))  # the sensor's beams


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
    a, e = (g.ravel() for g in np.meshgrid(az, ELEVATIONS))
    rays = np.c_[np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    return rays * (distance / rays[:, :1])


def lidar_ground_poles(stray: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A 64 x 1024 sensor 1 m above flat ground (rings out to 30 m), six poles 12-18 m out, each
    seen as a single column of returns, and `stray` single returns in the air (dust); with the
    labels 0 ground, 1 pole, 2 stray."""
    a, e = (g.ravel() for g in np.meshgrid(np.deg2rad(np.arange(0, 360, 360 / 1024)), ELEVATIONS))
    down = e < -0.02
    reach = 1.0 / np.tan(-e[down])
    ground = np.c_[reach * np.cos(a[down]), reach * np.sin(a[down]), np.full(down.sum(), -1.0)]
    ground = ground[reach < 30]
    poles = []
    for distance, azimuth in zip(np.linspace(12, 18, 6), np.linspace(0.3, 5.5, 6), strict=True):
        z = distance * np.tan(ELEVATIONS)
        z = z[(z > -1) & (z < 1.5)]
        xy = distance * np.array([np.cos(azimuth), np.sin(azimuth)])
        poles.append(np.c_[np.tile(xy, (z.size, 1)), z])
    pole = np.vstack(poles)
    dust = np.random.default_rng(0).uniform([-6, -6, 0.5], [6, 6, 2.0], (stray, 3))
    labels = np.r_[np.zeros(len(ground), int), np.ones(len(pole), int), np.full(stray, 2)]
    return np.vstack([ground, pole, dust]), labels
