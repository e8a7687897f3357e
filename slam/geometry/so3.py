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
    """The rotation vector of a rotation matrix, over the whole range up to pi: the jump check
    takes the log of deviations with no bound, where v / sin(angle) would divide noise by zero."""
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    cos = (r[0, 0] + r[1, 1] + r[2, 2] - 1) / 2
    sin = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) / 2
    angle = np.arctan2(sin, cos)  # well conditioned at 0 and pi alike, unlike arccos
    if angle < 1e-8:
        return v / 2
    if cos > -0.5:
        return v * angle / (2 * sin)
    # near pi the axis is in the symmetric part, R + R^T = 2 cos I + 2 (1 - cos) k k^T; the
    # antisymmetric part (2 sin k) only picks its sign
    outer = ((r + r.T) / 2 - cos * np.eye(3)) / (1 - cos)
    j = np.argmax(np.diag(outer))
    axis = outer[:, j] / np.sqrt(outer[j, j])
    if axis @ v < 0:
        axis = -axis
    return axis * angle
