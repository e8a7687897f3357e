"""Voxel-grid downsampling to centroids: one point per occupied voxel, so that a map's density does
not depend on how long the vehicle stood still or how often it passed."""

from __future__ import annotations

import numpy as np


def voxel_downsample(
    points: np.ndarray, voxel: float, intensity: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The centroid of each occupied voxel of edge `voxel` (m) and, when given, the mean intensity
    of its points. Voxel keys are taken relative to the cloud's minimum, so large coordinates
    neither overflow nor lose the cell boundaries to rounding."""
    centroids, mean_intensity, _ = voxel_downsample_stamped(points, voxel, intensity, None)
    return centroids, mean_intensity


def voxel_downsample_stamped(
    points: np.ndarray,
    voxel: float,
    intensity: np.ndarray | None,
    stamps: np.ndarray | None,
    origin: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """As `voxel_downsample`, and per voxel the earliest of its points' `stamps` (when given):
    the time the place was first seen, a time some scan was taken (a mean of two passes is not).
    `origin` (3,) places the grid (default: the cloud's minimum), so that the pieces of a cloud
    downsampled apart fall on the grid of the whole; no point may lie below it."""
    if voxel <= 0:
        raise ValueError(f"voxel size must be positive, got {voxel}")
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    values = None if intensity is None else np.asarray(intensity, dtype=np.float64).ravel()
    if values is not None and values.size != len(points):
        raise ValueError(f"{values.size} intensities for {len(points)} points")
    times = None if stamps is None else np.asarray(stamps, dtype=np.float64).ravel()
    if times is not None and times.size != len(points):
        raise ValueError(f"{times.size} stamps for {len(points)} points")
    if len(points) == 0:
        empty = np.zeros(0)
        return np.zeros((0, 3)), None if values is None else empty, None if times is None else empty
    corner = points.min(axis=0) if origin is None else np.asarray(origin, dtype=np.float64)
    ijk = np.floor((points - corner) / voxel).astype(np.int64)
    if ijk.min() < 0:
        raise ValueError("points below the grid's origin")
    ijk -= ijk.min(axis=0)  # the same voxels, keyed from this cloud's first
    span = ijk.max(axis=0) + 1
    if float(np.prod(span.astype(np.float64))) >= 2.0**63:
        raise ValueError(f"a {voxel} m grid over this cloud's extent has too many voxels to index")
    keys = ijk[:, 0] + span[0] * (ijk[:, 1] + span[1] * ijk[:, 2])
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()

    def mean(column: np.ndarray) -> np.ndarray:
        return np.bincount(inverse, weights=column, minlength=counts.size) / counts

    centroids = np.column_stack([mean(points[:, d]) for d in range(3)])
    earliest = None
    if times is not None:
        earliest = np.full(counts.size, np.inf)
        np.minimum.at(earliest, inverse, times)
    return centroids, None if values is None else mean(values), earliest
