"""The point a wheeled vehicle turns and tilts about, in the sensor frame, learned from the
registered steps.

A zero-turn mower spins about the midpoint of its drive wheels and shakes about the ground, while
its LiDAR sits ahead of that point and up on a mast: in a spin the sensor swings sideways on a
circle, in a roll it sways. For a rigid motion about an origin c the step's translation is
t = (I - R) c + chord · s, the swing plus the origin's own travel along the chord. Across the chord
that is linear in c, so the steps' normal equations give c wherever their rotations make it
observable: its position along the forward axis and its height from spins and shakes. A direction
no step has observed stays at the sensor (0).
"""

from __future__ import annotations

import numpy as np

MIN_INFORMATION = 0.02  # rad^2 of squared step rotation before a direction of c counts as known
REACH = 1.5  # m: the farthest a sensor may sit from the point its vehicle turns about


class WheelOrigin:
    def __init__(self, fixed: tuple[float, float, float] | None = None) -> None:
        self.fixed = None if fixed is None else np.asarray(fixed, dtype=np.float64)
        self.information = np.zeros((3, 3))  # sum of (Q A)^T (Q A)
        self.moment = np.zeros(3)  # sum of (Q A)^T Q t

    def observe(self, step: np.ndarray, chord: np.ndarray) -> None:
        """Learn from a registered step (4x4, sensor frame at its start) whose origin travelled
        along the unit `chord`."""
        across = _across(chord)
        swing = across @ (np.eye(3) - step[:3, :3])
        self.information += swing.T @ swing
        self.moment += swing.T @ (across @ step[:3, 3])

    def point(self) -> np.ndarray:
        """The origin (m, sensor frame): the configured one, else the learned one with every
        direction not yet observed at the sensor."""
        if self.fixed is not None:
            return self.fixed
        values, vectors = np.linalg.eigh(self.information)
        known = vectors[:, values >= MIN_INFORMATION]
        return known @ ((known.T @ self.moment) / values[values >= MIN_INFORMATION])

    def unknown_swing(self, step: np.ndarray, chord: np.ndarray) -> float:
        """How far (m) across the chord the step's swing could be from the one `point` predicts,
        for an origin up to REACH away in the directions not yet observed."""
        if self.fixed is not None:
            return 0.0
        values, vectors = np.linalg.eigh(self.information)
        unknown = vectors[:, values < MIN_INFORMATION]
        if not unknown.size:
            return 0.0
        swing = _across(chord) @ (np.eye(3) - step[:3, :3]) @ unknown
        return REACH * float(np.linalg.norm(swing, 2))


def _across(chord: np.ndarray) -> np.ndarray:
    """The projection that drops the part along `chord`."""
    return np.eye(3) - np.outer(chord, chord)
