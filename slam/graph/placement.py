"""Where the map starts: levelled by gravity, and, with GNSS, turned and moved onto ENU by the
first metres of good fixes (no initial heading is needed)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from slam.geometry.alignment import yaw_translation
from slam.gnss.fixes import GnssMeasurement


def level_transform(gravity: np.ndarray | None) -> np.ndarray:
    """The 4x4 rotation taking the first sensor frame to one whose z is up (identity without
    gravity); yaw is left as the sensor's."""
    out = np.eye(4)
    if gravity is None:
        return out
    down = np.asarray(gravity, dtype=np.float64)
    rot, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [down / np.linalg.norm(down)])
    out[:3, :3] = rot.as_matrix()
    return out


def antenna_positions(
    poses: np.ndarray, lever: np.ndarray, measurements: Sequence[GnssMeasurement]
) -> np.ndarray:
    """Antenna positions of the trajectory at each measurement's time (blended as the factor does)."""
    i = np.array([m.index for m in measurements])
    j = np.minimum(i + 1, poses.shape[0] - 1)
    a = np.array([m.alpha for m in measurements])[:, None]
    antenna = np.einsum("nij,j->ni", poses[:, :3, :3], lever) + poses[:, :3, 3]
    return (1 - a) * antenna[i] + a * antenna[j]


def enu_alignment(
    poses: np.ndarray,
    lever: np.ndarray,
    measurements: Sequence[GnssMeasurement],
    distance: float,
) -> np.ndarray | None:
    """Yaw and translation that put the trajectory's antenna on its fixes up to the first one
    `distance` metres from the first fix (all fixes when none is); None with fewer than two fixes
    apart. The displacement, not the path length: RTK jitter adds centimetres of path a second
    while the vehicle stands, and would end the fixes used before it drove off."""
    if len(measurements) < 2:
        return None
    enu = np.array([m.enu for m in measurements])
    away = np.linalg.norm(enu[:, :2] - enu[0, :2], axis=1)
    reached = np.flatnonzero(away >= distance)
    use = np.arange(len(enu)) <= (reached[0] if reached.size else len(enu) - 1)
    if away[use].max() < 0.5:
        return None  # standing still: no heading to be had
    rot, trans = yaw_translation(antenna_positions(poses, lever, measurements)[use], enu[use])
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot.as_matrix(), trans
    return out
