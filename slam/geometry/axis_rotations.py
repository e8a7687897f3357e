"""The 24 rotations that map coordinate axes onto coordinate axes: how IMUs are mounted inside
sensor housings, so a rotation fitted from data that lands near one is taken to be that one."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

AXIS_ALIGNED = Rotation.create_group("O")  # the cube's rotation group: 24 rotations


def nearest_axis_aligned(rotation: Rotation) -> tuple[Rotation, float]:
    """The axis-aligned rotation closest to `rotation` and the angle (degrees) between them."""
    angles = (AXIS_ALIGNED * rotation.inv()).magnitude()
    k = int(np.argmin(angles))
    return AXIS_ALIGNED[k], float(np.degrees(angles[k]))


def angle_between(a: Rotation, b: Rotation) -> float:
    """Degrees of the rotation that takes `a` to `b`."""
    return float(np.degrees((b * a.inv()).magnitude()))


def quaternion_list(rotation: Rotation) -> list[float]:
    """x, y, z, w rounded to 4 decimals with the sign a user would write (w >= 0, else the
    first non-zero component positive), as a config takes it."""
    q = np.round(rotation.as_quat(), 4) + 0.0  # + 0.0 turns -0.0 into 0.0
    lead = q[3] if q[3] != 0 else q[np.flatnonzero(q)[0]]
    return [float(v) + 0.0 for v in (q if lead > 0 else -q)]


def format_quaternion(rotation: Rotation | list[float]) -> str:
    """[x, y, z, w] as a config file writes it: [0, 0, 1, 0], [0.7071, 0, 0, 0.7071]."""
    q = rotation if isinstance(rotation, list) else quaternion_list(rotation)
    return "[" + ", ".join(f"{v:.4g}" for v in q) + "]"


def describe_turn(rotation: Rotation) -> str:
    """'180° about z', '90° about -x', '120° about [0.577, 0.577, 0.577]'."""
    vector = rotation.as_rotvec()
    angle = float(np.degrees(np.linalg.norm(vector)))
    if angle < 0.05:
        return "no turn"
    axis = vector / np.linalg.norm(vector)
    k = int(np.argmax(np.abs(axis)))
    if angle > 179.95 and axis[k] < 0:  # a half turn about -a is one about a
        axis = -axis
    if abs(axis[k]) > 0.999:
        name = ("-" if axis[k] < 0 else "") + "xyz"[k]
    else:
        name = "[" + ", ".join(f"{v:.3g}" for v in axis) + "]"
    return f"{angle:.0f}° about {name}"
