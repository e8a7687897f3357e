"""Point-to-plane ICP against a prepared target: its search structure (a k-d tree, or a
`NearestGrid`) is built once and shared by every start and every query, where Open3D's
`registration_icp` rebuilds its own tree on each call (at a loop target's 80,000 points that
build costs more than the iterations). The pairs' normal equations are summed in one compiled
pass that holds no lock, so two threads register at once."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from slam.geometry.nearest_grid import NearestGrid


@njit(cache=True, nogil=True)
def _normal_equations(
    moved: np.ndarray,
    distance: np.ndarray,
    nearest: np.ndarray,
    target: np.ndarray,
    normals: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """JᵀJ and Jᵀr of the paired points' plane distances (J: d/d[rotation, translation]), the
    pairs and their summed squared pairing distance."""
    hessian = np.zeros((6, 6))
    gradient = np.zeros(6)
    row = np.empty(6)
    pairs, squared = 0, 0.0
    for k in range(moved.shape[0]):
        if not np.isfinite(distance[k]):
            continue
        pairs += 1
        squared += distance[k] ** 2
        p, q, n = moved[k], target[nearest[k]], normals[nearest[k]]
        row[0] = p[1] * n[2] - p[2] * n[1]
        row[1] = p[2] * n[0] - p[0] * n[2]
        row[2] = p[0] * n[1] - p[1] * n[0]
        row[3:] = n
        residual = (p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1] + (p[2] - q[2]) * n[2]
        for a in range(6):
            gradient[a] += row[a] * residual
            for b in range(6):
                hessian[a, b] += row[a] * row[b]
    return hessian, gradient, pairs, squared


def point_to_plane_icp(
    source: np.ndarray,
    pairing: cKDTree | NearestGrid,
    normals: np.ndarray,
    start: np.ndarray,
    max_distance: float,
    iterations: int,
    convergence: float,
) -> np.ndarray:
    """The pose of `source` on the points of `pairing`, from `start`: each iteration pairs every
    source point with its nearest target point within `max_distance` and takes the Gauss-Newton
    step of the point-to-plane distances (small rotations about x, y and z, composed as Open3D
    composes them, and a translation, applied on the left). It stops after `iterations` steps,
    or once a step changes the fitness (the share of paired points) and the RMS pairing distance
    by less than `convergence` each, the criteria of Open3D's ICP; the pose stays where no point
    pairs."""
    target = pairing.data
    pose = np.array(start, dtype=np.float64)
    previous: tuple[float, float] | None = None
    for step in range(iterations + 1):
        moved = source @ pose[:3, :3].T + pose[:3, 3]
        distance, nearest = pairing.query(moved, distance_upper_bound=max_distance)
        hessian, gradient, pairs, squared = _normal_equations(
            moved, distance, nearest, target, normals
        )
        if pairs == 0:
            break
        fitness, rmse = pairs / len(source), float(np.sqrt(squared / pairs))
        if previous is not None and (
            abs(previous[0] - fitness) < convergence and abs(previous[1] - rmse) < convergence
        ):
            break
        if step == iterations:
            break
        previous = (fitness, rmse)
        try:
            delta = np.linalg.solve(hessian, -gradient)
        except np.linalg.LinAlgError:  # a plane or a line alone: no unique step
            break
        update = np.eye(4)
        update[:3, :3] = Rotation.from_euler("xyz", delta[:3]).as_matrix()  # as Open3D
        update[:3, 3] = delta[3:]
        pose = update @ pose
    return pose
