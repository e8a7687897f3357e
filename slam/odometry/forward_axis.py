"""The vehicle's forward axis in the sensor frame, so that predicted motion can keep a wheeled
vehicle's non-holonomic constraint: it moves along that axis, not sideways and not up.

In a solar row the scan barely constrains the pose along the panels' plane (its normals are all
parallel): a constant-velocity guess there carries any sideways or vertical slip of one step
into every later one. A mower's wheels allow neither, so the guess keeps only the step's forward
part. The axis is the principal direction of the registered steps (the sensor may be mounted
turned or tilted), or a configured one. The constraint holds at the point the vehicle turns and
tilts about (slam/odometry/wheel_origin.py), about which a sensor mounted off it swings; a spin
whose swing that point does not yet predict is left as it is.
"""

from __future__ import annotations

import numpy as np

from slam.geometry.so3 import so3_exp, so3_log
from slam.odometry.wheel_origin import REACH, WheelOrigin

LEARN_DISTANCE = 2.0  # m travelled before the learned axis is trusted
SWING_TOLERANCE = 0.01  # m a spin's predicted swing may be off before the spin is not held


class ForwardAxis:
    def __init__(
        self,
        axis: tuple[float, float, float] | None = None,
        wheel_origin: tuple[float, float, float] | None = None,
    ) -> None:
        self.wheel = WheelOrigin(wheel_origin)
        self.fixed = None if axis is None else np.asarray(axis, dtype=np.float64)
        if self.fixed is not None:
            norm = float(np.linalg.norm(self.fixed))
            if norm == 0:
                raise ValueError("odometry.advanced.forward_axis: must not be zero")
            self.fixed = self.fixed / norm
        self.scatter = np.zeros((3, 3))
        self.travelled = 0.0

    def observe(self, step: np.ndarray) -> None:
        """Learn from a registered step (4x4, sensor frame at its start): the axis from the wheel
        origin's travel, leaving out spins (which barely move it), and the wheel origin."""
        travel = step[:3, 3] - (np.eye(3) - step[:3, :3]) @ self.wheel.point()
        if not _spinning(step, travel):
            self.scatter += np.outer(travel, travel)
            self.travelled += float(np.linalg.norm(travel))
        chord = self._chord(step)
        if chord is not None:
            self.wheel.observe(step, chord)

    def axis(self) -> np.ndarray | None:
        """Unit forward axis (its sign does not matter), None until it is known."""
        if self.fixed is not None:
            return self.fixed
        if self.travelled < LEARN_DISTANCE:
            return None
        return np.linalg.eigh(self.scatter)[1][:, -1]

    def chord(self, step: np.ndarray) -> np.ndarray | None:
        """The direction a wheeled vehicle moves in over `step` (sensor frame at its start): the
        forward axis turned by half the step's rotation (an arc's chord). None until the axis is
        known, and for a spin while the wheel origin cannot tell its sensor's swing."""
        chord = self._chord(step)
        if chord is None:
            return None
        travel = step[:3, 3] - (np.eye(3) - step[:3, :3]) @ self.wheel.point()
        if _spinning(step, travel) and self.wheel.unknown_swing(step, chord) > SWING_TOLERANCE:
            return None
        return chord

    def _chord(self, step: np.ndarray) -> np.ndarray | None:
        axis = self.axis()
        if axis is None:
            return None
        half = so3_log(np.ascontiguousarray(step[:3, :3])) / 2
        return so3_exp(half) @ axis

    def along(self, step: np.ndarray) -> np.ndarray:
        """The step with the wheel origin's translation projected on its chord (the sensor
        swings about that origin by (I - R) origin), unchanged where there is no chord."""
        axis = self.chord(step)
        if axis is None:
            return step
        swing = (np.eye(3) - step[:3, :3]) @ self.wheel.point()
        out = step.copy()
        out[:3, 3] = axis * float(axis @ (step[:3, 3] - swing)) + swing
        return out


def _spinning(step: np.ndarray, travel: np.ndarray) -> bool:
    """Whether the step turns more than it travels: on a circle tighter than REACH (a sensor's
    swing about a point that far away would look like such a turn)."""
    angle = float(np.linalg.norm(so3_log(np.ascontiguousarray(step[:3, :3]))))
    return float(np.linalg.norm(travel)) < REACH * angle
