"""Point-to-plane ICP against a prepared target: its k-d tree is built once and shared by every
start and every query, where Open3D's `registration_icp` rebuilds its own tree on each call (at
a loop target's 80,000 points that build costs more than the iterations)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation


def point_to_plane_icp(
    source: np.ndarray,
    tree: cKDTree,
    normals: np.ndarray,
    start: np.ndarray,
    max_distance: float,
    iterations: int,
    convergence: float,
) -> np.ndarray:
    """The pose of `source` on the tree's points, from `start`: each iteration pairs every
    source point with its nearest target point within `max_distance` and takes the Gauss-Newton
    step of the point-to-plane distances (small rotations about x, y and z, composed as Open3D
    composes them, and a translation, applied on the left). It stops after `iterations` steps, or once a step changes the fitness (the share of
    paired points) and the RMS pairing distance by less than `convergence` each, the criteria
    of Open3D's ICP; the pose stays where no point pairs."""
    target = tree.data
    pose = np.array(start, dtype=np.float64)
    previous: tuple[float, float] | None = None
    for step in range(iterations + 1):
        moved = source @ pose[:3, :3].T + pose[:3, 3]
        distance, nearest = tree.query(moved, distance_upper_bound=max_distance)
        paired = np.isfinite(distance)
        if not paired.any():
            break
        fitness = float(paired.mean())
        rmse = float(np.sqrt(np.mean(distance[paired] ** 2)))
        if previous is not None and (
            abs(previous[0] - fitness) < convergence and abs(previous[1] - rmse) < convergence
        ):
            break
        if step == iterations:
            break
        previous = (fitness, rmse)
        points, normal = moved[paired], normals[nearest[paired]]
        residual = np.einsum("ij,ij->i", points - target[nearest[paired]], normal)
        jacobian = np.hstack([np.cross(points, normal), normal])
        try:
            delta = np.linalg.solve(jacobian.T @ jacobian, -jacobian.T @ residual)
        except np.linalg.LinAlgError:  # a plane or a line alone: no unique step
            break
        update = np.eye(4)
        update[:3, :3] = Rotation.from_euler("xyz", delta[:3]).as_matrix()  # as Open3D
        update[:3, 3] = delta[3:]
        pose = update @ pose
    return pose
