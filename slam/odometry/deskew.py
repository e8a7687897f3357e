"""Motion compensation of a sweep on its true time scale.

KISS-ICP deskews with the per-point times rescaled to [0, 1] between the earliest and the latest
point it is given, applying the whole step's motion across that span. For a full sweep the span is
the step, but a pre-filter can leave a sector: panel-and-pole at a row end keeps 40 ms of a
100 ms sweep, and KISS-ICP would then spread 100 ms of motion over 40 ms, distorting the scan by
centimetres along the motion and slipping the registration forward. Here each point moves with
the motion of the time that actually separates it from the pose's instant.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from slam.geometry.so3 import so3_log


def deskew(
    points: np.ndarray, times: np.ndarray, reference: float, duration: float, motion: np.ndarray
) -> np.ndarray:
    """Points (N, 3) measured at `times` (s), moved into the sensor frame at `reference` (s, same
    clock); `motion` (4x4) is the sensor's motion over the `duration` seconds ending at
    `reference`, in its frame at the start, and is taken as a constant twist."""
    omega, u = _twist(motion, duration)
    scale = (np.asarray(times, dtype=np.float64) - reference) / duration  # <= 0 up to the pose
    return _moved(np.ascontiguousarray(points, dtype=np.float64), scale, omega, u)


ROTATION_STEP = 5e-4  # s: points this close in time share one measured rotation


def deskew_turned(
    points: np.ndarray,
    times: np.ndarray,
    reference: float,
    duration: float,
    motion: np.ndarray,
    turning: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """As `deskew`, but each point turned by the measured rotation of its instant: `turning`
    gives, for instants (B,) on the points' clock, the rotations (B, 3, 3) from the sensor frame
    then into the frame at `reference`. On rough ground the sensor shakes at several hertz, and
    a constant twist over a sweep leaves centimetres of distortion at range; a gyro at 200 Hz
    sees the shaking. The translation stays the constant twist's."""
    _, u = _twist(motion, duration)
    offset = np.asarray(times, dtype=np.float64) - reference
    steps, which = _time_steps(offset)
    rotations = np.ascontiguousarray(turning(reference + steps * ROTATION_STEP), np.float64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    return _turned(points, rotations, which, offset / duration, u)


@njit(cache=True, nogil=True)
def _time_steps(offset):  # pragma: no cover - compiled
    """The distinct ROTATION_STEP multiples the offsets round to, ascending, and each offset's
    index among them (np.unique's result, counted over the few hundred steps of a sweep rather
    than sorted over its points)."""
    rounded = np.empty(offset.shape[0], np.int64)
    for i in range(offset.shape[0]):
        rounded[i] = np.int64(np.rint(offset[i] / ROTATION_STEP))
    low = rounded.min() if rounded.size else 0
    index = np.zeros(rounded.max() - low + 1 if rounded.size else 0, np.int64)
    for i in range(rounded.shape[0]):
        index[rounded[i] - low] = 1
    steps = np.empty(index.sum(), np.int64)
    m = 0
    for j in range(index.shape[0]):
        if index[j]:
            steps[m] = low + j
            index[j] = m
            m += 1
    which = np.empty(rounded.shape[0], np.int64)
    for i in range(rounded.shape[0]):
        which[i] = index[rounded[i] - low]
    return steps, which


@njit(cache=True, nogil=True)
def _turned(points, rotations, which, scale, u):  # pragma: no cover - compiled
    """Each point turned by its step's rotation and moved by its share `scale` of `u`."""
    out = np.empty_like(points)
    for i in range(points.shape[0]):
        r = rotations[which[i]]
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        s = scale[i]
        for a in range(3):
            out[i, a] = r[a, 0] * px + r[a, 1] * py + r[a, 2] * pz + s * u[a]
    return out


def _twist(motion: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The constant twist of `motion` over `duration`: its rotation vector and translation part."""
    if duration <= 0:
        raise ValueError(f"deskew: the motion's duration must be positive, not {duration}")
    omega = so3_log(np.ascontiguousarray(motion[:3, :3], dtype=np.float64))
    return omega, np.linalg.solve(_left_jacobian(omega), motion[:3, 3])


def _left_jacobian(omega: np.ndarray) -> np.ndarray:
    """SO(3)'s left Jacobian V(omega): a twist's translation part maps through it."""
    angle = float(np.linalg.norm(omega))
    k = np.array(
        [[0.0, -omega[2], omega[1]], [omega[2], 0.0, -omega[0]], [-omega[1], omega[0], 0.0]]
    )
    if angle < 1e-8:
        return np.eye(3) + 0.5 * k
    a = (1 - np.cos(angle)) / angle**2
    b = (angle - np.sin(angle)) / angle**3
    return np.eye(3) + a * k + b * (k @ k)


@njit(cache=True, nogil=True)
def _moved(points, scale, omega, u):  # pragma: no cover - compiled
    """exp(s * (omega, u)) applied to each point, s its own scale (scalar arithmetic, no
    per-point allocation)."""
    out = np.empty_like(points)
    for i in range(points.shape[0]):
        s = scale[i]
        wx, wy, wz = s * omega[0], s * omega[1], s * omega[2]
        vx, vy, vz = s * u[0], s * u[1], s * u[2]
        angle2 = wx * wx + wy * wy + wz * wz
        if angle2 < 1e-16:
            a, b, c = 1.0, 0.5, 1.0 / 6.0
        else:
            angle = np.sqrt(angle2)
            a = np.sin(angle) / angle
            b = (1 - np.cos(angle)) / angle2
            c = (angle - np.sin(angle)) / (angle2 * angle)
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        # R p = p + a (w x p) + b w x (w x p)
        cx, cy, cz = wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px
        ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
        # V v = v + b (w x v) + c w x (w x v)
        dx, dy, dz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
        ddx, ddy, ddz = wy * dz - wz * dy, wz * dx - wx * dz, wx * dy - wy * dx
        out[i, 0] = px + a * cx + b * ccx + vx + b * dx + c * ddx
        out[i, 1] = py + a * cy + b * ccy + vy + b * dy + c * ddy
        out[i, 2] = pz + a * cz + b * ccz + vz + b * dz + c * ddz
    return out
