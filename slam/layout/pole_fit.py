"""Poles from the map's pole points: a tight vertical cluster each, its axis where its points
gather, its foot on the ground under the axis, its top the highest point of its run of points.

A pole's top is often hidden: a sensor in front of a table sees its back poles only below the
panel. Where a pole's points stop well short of its table (more than `hidden_top` below the
typical gap between the table and the tops of the poles seen up to it), its top is put at that
typical gap under the table."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point, Polygon

from slam.layout.clusters import grid_clusters
from slam.layout.features import GroundHeight, Pole, Table


@dataclass(frozen=True)
class PoleFitOptions:
    cell: float = 0.1  # m, the grid that groups pole points into clusters
    radius: float = 0.08  # m from the axis: the pole's points (its radius, the map's noise)
    min_points: int = 4
    min_span: float = 0.3  # m of height the points must cover
    min_axis_share: float = 0.6  # of a cluster's points within `radius` of its axis
    max_gap: float = 0.3  # m: a larger vertical gap splits a cluster's points into runs
    table_margin: float = 0.15  # m beyond a table's outline for a pole to carry it
    neighbours: int = 2  # other poles within `neighbour_distance` of a pole under no table
    neighbour_distance: float = 5.0  # m
    hidden_top: float = 0.1  # m below the typical top under a table: the top was not seen


def _highest_run(z: np.ndarray, max_gap: float) -> np.ndarray:
    """Mask of the run of heights (gaps up to `max_gap`) holding the most points."""
    order = np.argsort(z)
    breaks = np.flatnonzero(np.diff(z[order]) > max_gap)
    starts, ends = np.r_[0, breaks + 1], np.r_[breaks + 1, z.size]
    k = int(np.argmax(ends - starts))
    mask = np.zeros(z.size, bool)
    mask[order[starts[k] : ends[k]]] = True
    return mask


def fit_pole(points: np.ndarray, z_ground: GroundHeight, o: PoleFitOptions) -> Pole | None:
    """The pole one cluster of points holds, or None where its support is too thin."""
    if len(points) < o.min_points:
        return None
    axis = np.median(points[:, :2], axis=0)
    near = np.linalg.norm(points[:, :2] - axis, axis=1) < o.radius
    if near.sum() < o.min_points or near.mean() < o.min_axis_share:
        return None
    axis = np.median(points[near, :2], axis=0)
    pts = points[near]
    run = _highest_run(pts[:, 2], o.max_gap)
    pts = pts[run]
    span = float(pts[:, 2].max() - pts[:, 2].min())
    if len(pts) < o.min_points or span < o.min_span:
        return None
    ground = float(z_ground(axis[:1], axis[1:])[0])
    height = float(pts[:, 2].max() - ground)
    if height < o.min_span:
        return None
    radial = np.linalg.norm(pts[:, :2] - axis, axis=1)
    quality = {
        "points": int(len(pts)),
        "span": round(span, 3),
        "seen_share": round(min(span / height, 1.0), 3),
        "radial_rms": round(float(np.sqrt(np.mean(radial**2))), 4),
    }
    return Pole("", np.r_[axis, ground], height, None, quality)


def fit_poles(
    points: np.ndarray,
    z_ground: GroundHeight,
    tables: list[Table] | None = None,
    options: PoleFitOptions | None = None,
) -> list[Pole]:
    """Every pole the pole points (N, 3) support, each with the table whose outline (plus a
    margin) it stands under; unnamed (see row_lines.name_poles). A pole under no table found
    (the outer rows' panels face away from a sensor inside the park) stands among other poles;
    alone it is a post of a fence or a wall."""
    o = options or PoleFitOptions()
    labels = grid_clusters(points[:, :2], o.cell)
    poles = []
    for k in range(int(labels.max()) + 1 if len(labels) else 0):
        pole = fit_pole(points[labels == k], z_ground, o)
        if pole is not None:
            poles.append(pole)
    outlines = [(t.id, Polygon(t.corners[:, :2]).buffer(o.table_margin)) for t in tables or []]
    for pole in poles:
        foot = Point(pole.foot[:2])
        pole.table = next((tid for tid, outline in outlines if outline.contains(foot)), None)
    if poles:
        feet = np.array([p.foot[:2] for p in poles])
        around = np.linalg.norm(feet[:, None] - feet[None], axis=2) < o.neighbour_distance
        crowd = around.sum(axis=1) - 1
        poles = [p for p, n in zip(poles, crowd, strict=True) if p.table or n >= o.neighbours]
    _hidden_tops(poles, tables or [], o)
    return poles


def _table_z(table: Table, xy: np.ndarray) -> float:
    """The height of the table's plane over `xy`."""
    c = table.corners
    normal = np.cross(c[1] - c[0], c[3] - c[0])
    return float(
        c[0, 2] - ((xy[0] - c[0, 0]) * normal[0] + (xy[1] - c[0, 1]) * normal[1]) / normal[2]
    )


def _hidden_tops(poles: list[Pole], tables: list[Table], o: PoleFitOptions) -> None:
    """Tops that stop short of their table put at the typical gap under it."""
    by_id = {t.id: t for t in tables}
    carried = [(p, _table_z(by_id[p.table], p.foot[:2])) for p in poles if p.table in by_id]
    if not carried:
        return
    gaps = np.array([z - (p.foot[2] + p.height) for p, z in carried])
    typical = float(np.median(gaps[gaps < np.percentile(gaps, 25) + o.hidden_top]))
    for (pole, z), gap in zip(carried, gaps, strict=True):
        seen = gap <= typical + o.hidden_top
        pole.quality["top_seen"] = float(seen)
        if not seen:
            pole.height = z - typical - pole.foot[2]
