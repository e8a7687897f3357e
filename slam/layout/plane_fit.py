"""A robust plane through noisy points with clutter: RANSAC on three-point samples, then least
squares on the inliers, twice."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Plane:
    normal: np.ndarray  # (3,) unit, up-facing
    centroid: np.ndarray  # (3,) of the inliers
    inliers: np.ndarray  # bool mask over the points fitted
    rms: float  # m, the inliers' distances

    def distance(self, points: np.ndarray) -> np.ndarray:
        return (points - self.centroid) @ self.normal


def _least_squares(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centroid = points.mean(axis=0)
    normal = np.linalg.svd(points - centroid, full_matrices=False)[2][2]
    return (normal if normal[2] >= 0 else -normal), centroid


def fit_plane(
    points: np.ndarray,
    threshold: float = 0.06,
    iterations: int = 200,
    rng: np.random.Generator | None = None,
) -> Plane | None:
    """The plane most points lie within `threshold` of; None for fewer than three points or no
    plane."""
    if len(points) < 3:
        return None
    rng = rng or np.random.default_rng(0)
    sample = points if len(points) <= 3000 else points[rng.choice(len(points), 3000, False)]
    triples = sample[rng.integers(0, len(sample), (iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    ok = norm > 1e-9
    if not ok.any():
        return None
    normals, anchors = normals[ok] / norm[ok, None], triples[ok, 0]
    offsets = np.einsum("hk,hk->h", anchors, normals)
    support = (np.abs(sample @ normals.T - offsets) < threshold).sum(axis=0)
    best = int(np.argmax(support))
    inliers = np.abs((points - anchors[best]) @ normals[best]) < threshold
    normal, centroid = normals[best], anchors[best]
    for _ in range(2):
        if inliers.sum() < 3:
            return None
        normal, centroid = _least_squares(points[inliers])
        distance = (points - centroid) @ normal
        inliers = np.abs(distance) < threshold
    rms = float(np.sqrt(np.mean(distance[inliers] ** 2))) if inliers.any() else np.inf
    return Plane(normal, centroid, inliers, rms)
