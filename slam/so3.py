"""Closed-form SO(3) exponential and logarithm, compiled: scipy's Rotation costs about a
millisecond a call, which the odometry would pay on every scan and Gauss-Newton step."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def so3_exp(w):  # pragma: no cover - compiled
    """Rodrigues: the rotation matrix of rotation vector w."""
    angle = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if angle < 1e-8:
        return np.eye(3) + k
    return np.eye(3) + np.sin(angle) / angle * k + (1 - np.cos(angle)) / angle**2 * (k @ k)


@njit(cache=True)
def so3_log(r):  # pragma: no cover - compiled
    """The rotation vector of a rotation matrix (angles below pi, as between nearby poses)."""
    cos = min(1.0, max(-1.0, (r[0, 0] + r[1, 1] + r[2, 2] - 1) / 2))
    angle = np.arccos(cos)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-8:
        return v / 2
    return v * angle / (2 * np.sin(angle))
