"""Point-to-line ICP in the plane: a 2D scan placed on a known wall map (segments)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.planar.lines import nearest_segment


@dataclass
class Placement:
    pose: np.ndarray  # (x, y, yaw): scan frame to map frame
    rmse: float  # of the matched points' distances to their walls, m
    matched: int  # points within the robust scale of a wall at the end
    iterations: int


def transform(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return points @ np.array([[c, s], [-s, c]]) + pose[:2]


def icp_to_walls(
    points: np.ndarray,
    segments: np.ndarray,
    initial: np.ndarray | None = None,
    max_distance: float = 0.2,
    iterations: int = 50,
    min_scale: float = 0.01,
) -> Placement:
    """The pose that puts `points` (scan frame) on the wall `segments` (map frame): Gauss-Newton
    on the point-to-line distances, pairs farther than `max_distance` left out and the rest
    weighted by Tukey's biweight at 4.685 robust sigmas (at least `min_scale`), so that what
    stands on the walls (shelves, nests) does not pull the scan off them."""
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    pose = np.zeros(3) if initial is None else np.asarray(initial, dtype=np.float64).copy()
    e = segments[:, 2:] - segments[:, :2]
    normals = np.column_stack([-e[:, 1], e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", normals, segments[:, :2])
    done = 0
    for _ in range(iterations):
        done += 1
        world = transform(points, pose)
        dist, which = nearest_segment(world, segments)
        keep = dist <= max_distance
        if keep.sum() < 3:
            break
        n, p, q = normals[which[keep]], world[keep], points[keep]
        residual = np.einsum("ij,ij->i", n, p) - offsets[which[keep]]
        c, s = np.cos(pose[2]), np.sin(pose[2])
        dp_dyaw = np.column_stack([-s * q[:, 0] - c * q[:, 1], c * q[:, 0] - s * q[:, 1]])
        jac = np.column_stack([n, np.einsum("ij,ij->i", n, dp_dyaw)])
        scale = max(4.685 * 1.4826 * float(np.median(np.abs(residual))), min_scale)
        w = np.sqrt(np.clip(1.0 - (residual / scale) ** 2, 0.0, None) ** 2)
        step, *_ = np.linalg.lstsq(jac * w[:, None], -residual * w, rcond=None)
        pose += step
        if np.linalg.norm(step[:2]) < 1e-7 and abs(step[2]) < 1e-8:
            break
    dist, _ = nearest_segment(transform(points, pose), segments)
    near = dist[dist <= max_distance]
    scale = max(4.685 * 1.4826 * float(np.median(near)), min_scale) if near.size else min_scale
    keep = dist <= scale
    rmse = float(np.sqrt(np.mean(dist[keep] ** 2))) if keep.any() else float("nan")
    return Placement(pose, rmse, int(keep.sum()), done)
