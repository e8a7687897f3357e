"""The paths of the simulated drives: straight corridors joined by arcs around the row ends, or by
spins in place and straight crossings (a zero-turn mower)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.sim.config import SimConfig
from slam.sim.smoothstep import smoothstep, smoothstep_slope

SPIN_RADIUS = 0.5  # m: a spin's wheels roll this far per radian (half a mower's track)


@dataclass(frozen=True)
class Segment:
    """A straight line (radius 0), an arc, or a spin in place, starting at `start` with heading
    `heading`. A spin's length is its wheels' travel, SPIN_RADIUS per radian."""

    start: tuple[float, float]
    heading: float
    length: float
    curvature: float = 0.0  # 1/m, positive = left turn
    spin: bool = False
    headland: bool = False  # a zero-turn mower's crossing: steered straight, at turn speed

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 2) and headings at distances s along this segment."""
        x0, y0 = self.start
        if self.spin:
            return np.tile([x0, y0], (s.size, 1)), self.heading + self.curvature * s
        if self.curvature == 0:
            return np.c_[x0 + s * np.cos(self.heading), y0 + s * np.sin(self.heading)], np.full(
                s.shape, self.heading
            )
        k = self.curvature
        heading = self.heading + k * s
        x = x0 + (np.sin(heading) - np.sin(self.heading)) / k
        y = y0 - (np.cos(heading) - np.cos(self.heading)) / k
        return np.c_[x, y], heading

    def end(self) -> tuple[tuple[float, float], float]:
        p, h = self.at(np.array([self.length]))
        return (float(p[0, 0]), float(p[0, 1])), float(h[0])


class Path:
    """Segments joined end to end; evaluated by distance travelled."""

    def __init__(self, start: tuple[float, float], heading: float) -> None:
        self.segments: list[Segment] = []
        self._pos, self._heading = start, heading

    def straight(self, length: float, headland: bool = False) -> Path:
        return self._add(length, 0.0, headland=headland)

    def turn(self, angle: float, radius: float) -> Path:
        """Turn by `angle` (rad, positive = left) on a circle of `radius`."""
        return self._add(abs(angle) * radius, np.sign(angle) / radius)

    def spin(self, angle: float) -> Path:
        """Turn by `angle` (rad, positive = left) in place."""
        return self._add(abs(angle) * SPIN_RADIUS, np.sign(angle) / SPIN_RADIUS, spin=True)

    def _add(
        self, length: float, curvature: float, spin: bool = False, headland: bool = False
    ) -> Path:
        seg = Segment(self._pos, self._heading, length, curvature, spin, headland)
        self.segments.append(seg)
        self._pos, self._heading = seg.end()
        return self

    @property
    def length(self) -> float:
        return float(sum(s.length for s in self.segments))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2), headings and curvatures at distances s (clamped to the path)."""
        s = np.clip(s, 0.0, self.length)
        bounds = self.bounds()
        which = self._which(s, bounds)
        pos = np.zeros((s.size, 2))
        heading = np.zeros(s.size)
        curvature = np.zeros(s.size)
        for i, seg in enumerate(self.segments):
            sel = which == i
            if sel.any():
                pos[sel], heading[sel] = seg.at(s[sel] - bounds[i])
                curvature[sel] = seg.curvature
        return pos, heading, curvature

    def corridor_window(self, s: np.ndarray, ramp: float) -> tuple[np.ndarray, np.ndarray]:
        """A weight for the steering wobble and its derivative by s: 1 along the straights, 0 on
        spins and headland crossings, rising and falling over `ramp` m at each straight's ends."""
        s = np.clip(s, 0.0, self.length)
        bounds = self.bounds()
        which = self._which(s, bounds)
        weight, slope = np.zeros(s.size), np.zeros(s.size)
        for i, seg in enumerate(self.segments):
            sel = which == i
            if seg.spin or seg.headland or not sel.any():
                continue
            into = (s[sel] - bounds[i]) / ramp
            left = (seg.length - (s[sel] - bounds[i])) / ramp
            rise, fall = smoothstep(into), smoothstep(left)
            weight[sel] = rise * fall
            slope[sel] = (smoothstep_slope(into) * fall - rise * smoothstep_slope(left)) / ramp
        return weight, slope

    def _which(self, s: np.ndarray, bounds: np.ndarray) -> np.ndarray:
        """The segment each distance falls on."""
        return np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.segments) - 1)

    def bounds(self) -> np.ndarray:
        """Distance at the start of each segment, and the path's length."""
        return np.cumsum([0.0] + [seg.length for seg in self.segments])


def corridor_y(config: SimConfig, corridor: int) -> float:
    """y of the centre line of corridor i, between rows i and i+1."""
    return (corridor + 0.5) * config.park.row_spacing


def build_path(config: SimConfig) -> Path:
    """`row`: down one corridor. `serpentine`: corridors joined at the row ends, then along the
    headland back into the first corridor and over the start (eastwards after an even number of
    corridors, westwards after an odd one)."""
    drive, park = config.drive, config.park
    y0 = corridor_y(config, drive.corridor)
    path = Path((drive.start_x, y0), 0.0)
    past_end = 4.0  # m beyond the rows before turning or stopping
    run = park.row_length + past_end - drive.start_x
    if drive.scenario == "row":
        return path.straight(run)
    spot = drive.turn == "spot"
    path.straight(run)
    for i in range(drive.corridors - 1):
        side = 1 if i % 2 == 0 else -1
        if spot:
            _spot_shift(path, side, park.row_spacing)
        else:
            path.turn(side * np.pi, park.row_spacing / 2)
        path.straight(park.row_length + 2 * past_end)
    # Heading west at the west headland (even) or east at the east one (odd): south to the first
    # corridor, turning left or right.
    even = drive.corridors % 2 == 0
    side = 1 if even else -1
    width = (drive.corridors - 1) * park.row_spacing
    if spot:
        _spot_shift(path, side, width)
    else:
        headland = 2.0
        path.turn(side * np.pi / 2, headland)
        path.straight(max(width - 2 * headland, 0.0))
        path.turn(side * np.pi / 2, headland)
    if even:
        return path.straight(park.row_length / 3)
    return path.straight(park.row_length + 2 * past_end - drive.start_x)


def _spot_shift(path: Path, side: int, width: float) -> None:
    """A zero-turn mower's move into the lane `width` to its `side` (1: left), heading back: spin
    a quarter turn, cross, spin again. The crossing is steered straight (no wobble)."""
    path.spin(side * np.pi / 2).straight(width, headland=True).spin(side * np.pi / 2)
