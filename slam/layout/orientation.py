"""The conventions of a panel's orientation: tilt from level, azimuth of the facing direction.

Tilt is the angle between the panel's plane and the level plane (0 = flat). Azimuth is the compass
bearing of the horizontal direction the panel faces (its up-facing normal projected on the level
plane), in degrees clockwise from north of the local ENU frame: 180 faces south, 90 east.
"""

from __future__ import annotations

import numpy as np


def corners_normal(corners: np.ndarray) -> np.ndarray:
    """Up-facing unit normal of the plane of four corners (the cross product of the diagonals)."""
    n = np.cross(corners[2] - corners[0], corners[3] - corners[1])
    n = n / np.linalg.norm(n)
    return n if n[2] >= 0 else -n


def tilt_deg(normal: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(normal[2]) / np.linalg.norm(normal), 0, 1))))


def azimuth_deg(normal: np.ndarray) -> float:
    n = normal if normal[2] >= 0 else -normal
    return float(np.degrees(np.arctan2(n[0], n[1])) % 360.0)


def angle_difference_deg(a: float, b: float) -> float:
    """a - b wrapped to [-180, 180)."""
    return float((a - b + 180.0) % 360.0 - 180.0)
