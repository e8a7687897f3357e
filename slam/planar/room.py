"""A room's walls from 2D scans (the YDLIDAR study): points grouped, a RANSAC line per group, the
walls cut at their corners, the stretches that returned nothing (glass, occlusion) filled.

Grouping:
- `quadrant`: four sectors around the room's centre (the points' median), bounded by the
  diagonals of the room's main direction (that of the best line over all points), so that each
  holds one wall of a four-walled room;
- `quadrant_median`: as `quadrant`, each sector fitted to its points beyond their median depth
  (distance outward from the centre): furniture stands in front of walls;
- `sequential`: sequential RANSAC over all points; each sector's wall is then the farthest line
  in it that runs across the sector.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from slam.planar.lines import (
    Line,
    Segment,
    Selection,
    gaps_along,
    ransac_line,
    refine_line,
    sequential_lines,
)

Grouping = Literal["quadrant", "quadrant_median", "sequential"]
GROUPINGS: tuple[str, ...] = ("quadrant", "quadrant_median", "sequential")


class RoomConfig(BaseModel):
    """What `slam room` does; written next to its results as config.yaml."""

    model_config = ConfigDict(extra="forbid")
    grouping: Grouping = Field("quadrant", description="quadrant, quadrant_median or sequential")
    selection: Selection = Field(
        "inliers",
        description="RANSAC model choice: inliers (undeveloped), extent (developed) or rmse",
    )
    inlier_distance: float = Field(0.03, gt=0, description="m, RANSAC's inlier band")
    confidence: float = Field(0.99, gt=0, lt=1, description="RANSAC's p for its iteration count")
    min_inliers: int = Field(10, ge=2, description="points a wall needs")
    min_gap: float = Field(
        0.10, gt=0, description="m without a return along a wall that is reported and filled"
    )
    fill_spacing: float = Field(0.01, gt=0, description="m between the points that fill a gap")
    seed: int = 0


@dataclass
class Wall:
    sector: int  # 0: along +x of the room frame, then counter-clockwise
    segment: Segment  # corner to corner
    inliers: int
    rmse: float
    gaps: list[tuple[float, float]] = field(default_factory=list)  # along the line

    def to_dict(self) -> dict:
        ends = lambda a, b: self.segment.line.point_at(np.array([a, b]))  # noqa: E731
        return self.segment.to_dict() | {
            "sector": self.sector,
            "inliers": self.inliers,
            "rmse_m": self.rmse,
            "gaps": [
                {"from": ends(a, b)[0].tolist(), "to": ends(a, b)[1].tolist(), "length_m": b - a}
                for a, b in self.gaps
            ],
        }


@dataclass
class Room:
    walls: list[Wall]
    corners: np.ndarray  # (4, 2), corner k between wall k and wall k + 1
    filled: np.ndarray  # (M, 2): the gaps' fill points
    lines: list[Segment]  # every line found (sequential grouping), else the walls' segments
    centre: np.ndarray
    main_angle: float  # radians, the room frame's x axis

    @property
    def dimensions(self) -> tuple[float, float]:
        """Mean distance between opposite walls: along the room's x axis, then its y axis."""
        w = self.walls
        across = []
        for a, b in ((0, 2), (1, 3)):
            ends = w[b].segment.ends
            across.append(float(np.mean(np.abs(w[a].segment.line.distance(ends)))))
        return across[0], across[1]

    @property
    def area(self) -> float:
        x, y = self.corners[:, 0], self.corners[:, 1]
        return float(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def sector_of(points: np.ndarray, centre: np.ndarray, main_angle: float) -> np.ndarray:
    """0 (+x), 1 (+y), 2 (-x), 3 (-y) of the room frame, split on the diagonals."""
    local = (points - centre) @ _rotation(main_angle)
    bearing = np.arctan2(local[:, 1], local[:, 0])
    return np.floor((bearing + np.pi / 4) / (np.pi / 2)).astype(np.int64) % 4


def _outward(sector: int, main_angle: float) -> np.ndarray:
    a = main_angle + sector * np.pi / 2
    return np.array([np.cos(a), np.sin(a)])


def _facing(line: Line, outward: np.ndarray) -> Line:
    """The same line with its normal pointing outward (so distances grow away from the room)."""
    if line.normal @ outward < 0:
        return Line(-line.normal, -line.offset)
    return line


def _sector_walls(
    points: np.ndarray,
    centre: np.ndarray,
    main_angle: float,
    config: RoomConfig,
    rng: np.random.Generator,
) -> tuple[list[tuple[Line, int, float]], list[Segment]]:
    sector = sector_of(points, centre, main_angle)
    found: list[tuple[Line, int, float]] = []
    if config.grouping == "sequential":
        lines = sequential_lines(
            points,
            config.inlier_distance,
            rng,
            config.selection,
            config.min_inliers,
            confidence=config.confidence,
        )
        for k in range(4):
            out = _outward(k, main_angle)
            best: tuple[float, Segment] | None = None
            for seg in lines:
                mid = seg.line.point_at(0.5 * (seg.start + seg.end))
                across = abs(seg.line.normal @ out) > np.cos(np.radians(30))
                if across and sector_of(mid[None], centre, main_angle)[0] == k:
                    depth = float((mid - centre) @ out)
                    if best is None or depth > best[0]:
                        best = (depth, seg)
            if best is None:
                raise ValueError(f"no wall found in sector {k} (of 4) of the room")
            fit = refine_line(points, best[1].line, config.inlier_distance)
            found.append((_facing(fit.line, out), int(fit.inliers.sum()), fit.rmse))
        return found, lines
    for k in range(4):
        out = _outward(k, main_angle)
        group = points[sector == k]
        searched = group
        if config.grouping == "quadrant_median" and len(group):
            depth = (group - centre) @ out
            searched = group[depth >= np.median(depth)]
        fit = ransac_line(
            searched,
            config.inlier_distance,
            rng,
            config.selection,
            config.confidence,
            min_inliers=config.min_inliers,
        )
        if fit is None:
            raise ValueError(
                f"no wall found in sector {k} (of 4) of the room: {len(group)} points there"
            )
        if abs(fit.line.normal @ out) < np.cos(np.pi / 4):
            raise ValueError(
                f"no wall found in sector {k} (of 4) of the room: its best line runs "
                f"along the sector, not across it"
            )
        if searched is not group:  # found on the far half, fitted to the whole sector
            fit = refine_line(group, fit.line, config.inlier_distance)
        found.append((_facing(fit.line, out), int(fit.inliers.sum()), fit.rmse))
    return found, []


def fit_room(points: np.ndarray, config: RoomConfig | None = None) -> Room:
    """The four walls of a room scanned from inside; raises ValueError where a wall is missing."""
    config = config or RoomConfig()
    rng = np.random.default_rng(config.seed)
    points = np.asarray(points, dtype=np.float64)[:, :2]
    if len(points) < 4 * config.min_inliers:
        raise ValueError(f"{len(points)} points are too few for a room")
    centre = np.median(points, axis=0)
    main = ransac_line(points, config.inlier_distance, rng, "inliers", config.confidence)
    main_angle = float(np.arctan2(main.line.normal[1], main.line.normal[0])) if main else 0.0
    found, lines = _sector_walls(points, centre, main_angle, config, rng)
    corners = []
    for k in range(4):
        corner = found[k][0].intersect(found[(k + 1) % 4][0])
        if corner is None:
            raise ValueError(f"walls {k} and {(k + 1) % 4} are parallel: no corner between them")
        corners.append(corner)
    corners = np.array(corners)
    walls, fills = [], []
    for k, (line, count, rmse) in enumerate(found):
        a, b = line.along(corners[[k - 1, k]])  # between the corners on either side
        start, end = min(a, b), max(a, b)
        near = np.abs(line.distance(points)) <= config.inlier_distance
        t = line.along(points[near])
        gaps = gaps_along(t, start, end, config.min_gap)
        for g0, g1 in gaps:
            fills.append(line.point_at(np.arange(g0, g1, config.fill_spacing)))
        walls.append(Wall(k, Segment(line, start, end, count), count, rmse, gaps))
    filled = np.concatenate(fills) if fills else np.zeros((0, 2))
    return Room(walls, corners, filled, lines or [w.segment for w in walls], centre, main_angle)
