"""The vehicle's forward axis in the sensor frame, so that predicted motion can keep a wheeled
vehicle's non-holonomic constraint: it moves along that axis, not sideways and not up.

In a solar row the scan barely constrains the pose along the panels' plane (its normals are all
parallel): a constant-velocity guess there carries any sideways or vertical slip of one step
into every later one. A mower's wheels allow neither, so the guess keeps only the step's forward
part. The axis is the principal direction of the registered steps (the sensor may be mounted
turned or tilted), or a configured one.
"""

from __future__ import annotations

import numpy as np

from slam.geometry.so3 import so3_exp, so3_log

LEARN_DISTANCE = 2.0  # m travelled before the learned axis is trusted


class ForwardAxis:
    def __init__(
        self,
        axis: tuple[float, float, float] | None = None,
        wheel_origin: tuple[float, float, float] | None = None,
    ) -> None:
        self.origin = np.zeros(3) if wheel_origin is None else np.asarray(wheel_origin, float)
        self.fixed = None if axis is None else np.asarray(axis, dtype=np.float64)
        if self.fixed is not None:
            norm = float(np.linalg.norm(self.fixed))
            if norm == 0:
                raise ValueError("odometry.advanced.forward_axis: must not be zero")
            self.fixed = self.fixed / norm
        self.scatter = np.zeros((3, 3))
        self.travelled = 0.0

    def observe(self, step: np.ndarray) -> None:
        """Learn from a registered step (4x4, sensor frame at its start)."""
        t = step[:3, 3]
        self.scatter += np.outer(t, t)
        self.travelled += float(np.linalg.norm(t))

    def axis(self) -> np.ndarray | None:
        """Unit forward axis (its sign does not matter), None until it is known."""
        if self.fixed is not None:
            return self.fixed
        if self.travelled < LEARN_DISTANCE:
            return None
        return np.linalg.eigh(self.scatter)[1][:, -1]

    def chord(self, step: np.ndarray) -> np.ndarray | None:
        """The direction a wheeled vehicle moves in over `step` (sensor frame at its start): the
        forward axis turned by half the step's rotation (an arc's chord); None until known."""
        axis = self.axis()
        if axis is None:
            return None
        half = so3_log(np.ascontiguousarray(step[:3, :3])) / 2
        return so3_exp(half) @ axis

    def along(self, step: np.ndarray) -> np.ndarray:
        """The step with the wheel origin's translation projected on its chord (the sensor
        swings about that origin by (I - R) origin), unchanged until the axis is known."""
        axis = self.chord(step)
        if axis is None:
            return step
        swing = (np.eye(3) - step[:3, :3]) @ self.origin
        out = step.copy()
        out[:3, 3] = axis * float(axis @ (step[:3, 3] - swing)) + swing
        return out
