"""The paths of the simulated drives: straight corridors joined by arcs around the row ends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.sim.config import SimConfig


@dataclass(frozen=True)
class Segment:
    """A straight line (radius 0) or an arc, starting at `start` with heading `heading`."""

    start: tuple[float, float]
    heading: float
    length: float
    curvature: float = 0.0  # 1/m, positive = left turn

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 2) and headings at distances s along this segment."""
        x0, y0 = self.start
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

    def straight(self, length: float) -> Path:
        return self._add(length, 0.0)

    def turn(self, angle: float, radius: float) -> Path:
        """Turn by `angle` (rad, positive = left) on a circle of `radius`."""
        return self._add(abs(angle) * radius, np.sign(angle) / radius)

    def _add(self, length: float, curvature: float) -> Path:
        seg = Segment(self._pos, self._heading, length, curvature)
        self.segments.append(seg)
        self._pos, self._heading = seg.end()
        return self

    @property
    def length(self) -> float:
        return float(sum(s.length for s in self.segments))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2), headings and curvatures at distances s (clamped to the path)."""
        s = np.clip(s, 0.0, self.length)
        bounds = np.cumsum([0.0] + [seg.length for seg in self.segments])
        which = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.segments) - 1)
        pos = np.zeros((s.size, 2))
        heading = np.zeros(s.size)
        curvature = np.zeros(s.size)
        for i, seg in enumerate(self.segments):
            sel = which == i
            if sel.any():
                pos[sel], heading[sel] = seg.at(s[sel] - bounds[i])
                curvature[sel] = seg.curvature
        return pos, heading, curvature


def corridor_y(config: SimConfig, corridor: int) -> float:
    """y of the centre line of corridor i, between rows i and i+1."""
    return (corridor + 0.5) * config.park.row_spacing


def build_path(config: SimConfig) -> Path:
    """`row`: down one corridor. `serpentine`: corridors joined by U-turns around the row ends, then
    back along the west headland into the first corridor, past the start."""
    drive, park = config.drive, config.park
    y0 = corridor_y(config, drive.corridor)
    path = Path((drive.start_x, y0), 0.0)
    past_end = 4.0  # m beyond the rows before turning or stopping
    run = park.row_length + past_end - drive.start_x
    if drive.scenario == "row":
        return path.straight(run)
    r = park.row_spacing / 2
    path.straight(run)
    for i in range(drive.corridors - 1):
        path.turn(np.pi if i % 2 == 0 else -np.pi, r)
        path.straight(park.row_length + 2 * past_end)
    # The last corridor ends at the west headland; go south along it and back into the first one.
    headland = 2.0
    path.turn(np.pi / 2, headland)
    path.straight(max((drive.corridors - 1) * park.row_spacing - 2 * headland, 0.0))
    path.turn(np.pi / 2, headland)
    return path.straight(park.row_length / 3)
