"""What the layout holds: tables, poles and row centre lines, in the local ENU frame (metres).

A table's corners run counter-clockwise seen from above, its low edge first: corners[0] ->
corners[1] is the low edge, corners[2] -> corners[3] the high edge.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from slam.layout.orientation import azimuth_deg, corners_normal, tilt_deg

# z_ground(x, y) -> ground height (m) at arrays of positions: what heights are measured from
GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Table:
    """One panel table: a rectangle in its plane."""

    id: str
    row: int
    corners: np.ndarray  # (4, 3) ENU, low edge first, counter-clockwise from above
    tilt_deg: float  # the panel plane's angle from level
    azimuth_deg: float  # where the panel faces: clockwise from north, 180 = south
    length: float  # m, along the low and high edges (mean of the two)
    width: float  # m, up the slope (mean of the two short edges)
    low_edge_height: float  # m above the ground under the low edge's midpoint
    high_edge_height: float  # m above the ground under the high edge's midpoint
    quality: dict[str, float] = field(default_factory=dict)

    @property
    def centre(self) -> np.ndarray:
        return self.corners.mean(axis=0)


@dataclass
class Pole:
    """One pole: its foot on the ground, its height up to its top, the table it carries."""

    id: str
    foot: np.ndarray  # (3,) ENU: the axis' point on the ground
    height: float  # m from the foot to the top
    table: str | None
    quality: dict[str, float] = field(default_factory=dict)


@dataclass
class RowLine:
    """A row's centre line: through the middles of its tables' short edges, west to east along
    the row."""

    row: int
    points: np.ndarray  # (K, 3) ENU
    tables: list[str]
    quality: dict[str, float] = field(default_factory=dict)


@dataclass
class Layout:
    tables: list[Table] = field(default_factory=list)
    poles: list[Pole] = field(default_factory=list)
    rows: list[RowLine] = field(default_factory=list)


def table_from_corners(
    id: str,
    row: int,
    corners: np.ndarray,
    z_ground: GroundHeight,
    quality: dict[str, float] | None = None,
) -> Table:
    """A table with its tilt, azimuth, sizes and heights derived from its corners (the same
    derivation for the truth and for a fit, so that both follow one convention)."""
    corners = np.asarray(corners, dtype=np.float64)
    normal = corners_normal(corners)
    low = (corners[0] + corners[1]) / 2
    high = (corners[2] + corners[3]) / 2
    ground = z_ground(np.array([low[0], high[0]]), np.array([low[1], high[1]]))
    edge = np.linalg.norm(np.diff(corners[[0, 1, 2, 3, 0]], axis=0), axis=1)
    return Table(
        id=id,
        row=row,
        corners=corners,
        tilt_deg=tilt_deg(normal),
        azimuth_deg=azimuth_deg(normal),
        length=float((edge[0] + edge[2]) / 2),
        width=float((edge[1] + edge[3]) / 2),
        low_edge_height=float(low[2] - ground[0]),
        high_edge_height=float(high[2] - ground[1]),
        quality=dict(quality or {}),
    )
