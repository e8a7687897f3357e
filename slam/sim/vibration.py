"""A mower shaking on rough ground: roll and pitch at 3-7 Hz and a vertical bounce.

Each is a sum of a few sinusoids whose frequencies and phases come from the seed. The shaking grows
in with the wheels' speed, so a mower at rest is still and one spinning in place shakes too.
"""

from __future__ import annotations

import numpy as np

from slam.sim.smoothstep import smoothstep

FREQUENCIES = (3.0, 7.0)  # Hz
WAVES = 3  # sinusoids per axis
BOUNCE = 0.5  # m of bounce per rad of roll and pitch amplitude
FULL_SPEED = 0.5  # m/s of the wheels at which the shaking is full


class Vibration:
    """Roll and pitch (rad) and bounce (m) whose peaks stay within `amplitude` (rad) and
    BOUNCE × `amplitude` (m)."""

    def __init__(self, amplitude: float, seed: int) -> None:
        rng = np.random.default_rng([seed, 11])
        self.frequency = rng.uniform(*FREQUENCIES, (3, WAVES))
        self.phase = rng.uniform(0.0, 2 * np.pi, (3, WAVES))
        weight = rng.uniform(0.5, 1.0, (3, WAVES))
        scale = np.array([amplitude, amplitude, BOUNCE * amplitude])
        self.amplitude = scale[:, None] * weight / weight.sum(axis=1, keepdims=True)

    def at(self, t: np.ndarray, wheel_speed: np.ndarray) -> np.ndarray:
        """(3, N): roll, pitch and bounce at times t, for the wheels' speed (m/s) at those times."""
        phase = 2 * np.pi * self.frequency[..., None] * t + self.phase[..., None]
        waves = np.einsum("aw,awn->an", self.amplitude, np.sin(phase))
        return waves * smoothstep(np.abs(wheel_speed) / FULL_SPEED)
