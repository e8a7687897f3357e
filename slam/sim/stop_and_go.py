"""The speed profile of a zero-turn mower: it stops before and after every spin.

Each segment of the path is driven from rest to rest: the speed rises along a quintic smoothstep,
cruises and falls the same way, then the mower dwells a moment. Speed, acceleration and jerk are
continuous, so a spin's yaw rate and angular acceleration are smooth too.
"""

from __future__ import annotations

import numpy as np

from slam.sim.config import DriveConfig
from slam.sim.drives import SPIN_RADIUS, Path
from slam.sim.smoothstep import smoothstep_integral

ACCELERATION = 0.4  # m/s^2, the peak of a straight's speed ramp
SPIN_ACCELERATION = 2.0  # rad/s^2, the peak of a spin's yaw-rate ramp
DWELL = 0.5  # s at rest between segments
PEAK = 1.875  # the smoothstep's steepest slope: a ramp of T s to speed V peaks at 1.875 V / T


class StopAndGo:
    """Distance along `path` as a function of time: after the standstill, segment by segment."""

    def __init__(self, drive: DriveConfig, path: Path) -> None:
        lengths = np.array([seg.length for seg in path.segments])
        speed = np.zeros(lengths.size)
        accel = np.zeros(lengths.size)
        for i, seg in enumerate(path.segments):
            if seg.spin:
                speed[i] = np.deg2rad(drive.spin_rate) * SPIN_RADIUS
                accel[i] = SPIN_ACCELERATION * SPIN_RADIUS
            else:
                speed[i] = (
                    drive.speed if seg.curvature == 0 and not seg.headland else drive.turn_speed
                )
                accel[i] = ACCELERATION
        ramp = PEAK * speed / accel
        # A segment too short to reach its speed: ramp up and straight down again, as steep.
        short = lengths < speed * ramp
        speed[short] = np.sqrt(lengths[short] * accel[short] / PEAK)
        ramp[short] = PEAK * speed[short] / accel[short]
        self.lengths, self.speed, self.ramp = lengths, speed, ramp
        self.cruise = np.maximum(lengths / np.maximum(speed, 1e-12) - ramp, 0.0)
        durations = 2 * ramp + self.cruise + DWELL
        self.starts = drive.standstill + np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        self.offsets = path.bounds()[:-1]
        self.end = float(self.starts[-1] + 2 * ramp[-1] + self.cruise[-1])

    def distance(self, t: np.ndarray) -> np.ndarray:
        """Distance along the path at times t (0 before the start, the length after the end)."""
        t = np.asarray(t, dtype=np.float64)
        k = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, self.starts.size - 1)
        tau = np.maximum(t - self.starts[k], 0.0)
        v, ramp, cruise, length = self.speed[k], self.ramp[k], self.cruise[k], self.lengths[k]
        rising = v * ramp * smoothstep_integral(np.clip(tau / ramp, 0.0, 1.0))
        cruising = v * np.clip(tau - ramp, 0.0, cruise)
        u = np.clip((tau - ramp - cruise) / ramp, 0.0, 1.0)
        falling = v * ramp * (u - smoothstep_integral(u))
        along = np.minimum(rising + cruising + falling, length)
        return self.offsets[k] + along
