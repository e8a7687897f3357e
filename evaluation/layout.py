"""The as-built layout, the rasters and the LAZ against the simulator's truth
(layout_truth.geojson, terrain_truth.npz): what scripts/bench_layout.py scores.

Only what the map shows is asked for: a truth table is in view when map points lie on most of
its surface, a truth pole when map points run up its axis. Fitted features are matched one to one
with the truth by distance; a fitted feature near no truth feature is false.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from slam.layout.features import Pole, Table
from slam.layout.georeference import Frame
from slam.layout.orientation import angle_difference_deg

POLE_CLASS = 65  # slam export's LAS class of pole points


def _match(a: np.ndarray, b: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """One-to-one pairs (i, j) of points a[i], b[j] (horizontal) closer than `radius`."""
    if len(a) == 0 or len(b) == 0:
        return []
    d = np.linalg.norm(a[:, None, :2] - b[None, :, :2], axis=2)
    i, j = linear_sum_assignment(np.where(d < radius, d, 1e6))
    return [(int(p), int(q)) for p, q in zip(i, j, strict=True) if d[p, q] < radius]


def tables_in_view(
    tables: list[Table], points: np.ndarray, share: float = 0.7, reach: float = 0.15
) -> np.ndarray:
    """Per truth table: whether map points lie within `reach` of `share` of its surface (its
    rectangle sampled every 0.25 m)."""
    tree = cKDTree(points)
    seen = []
    for t in tables:
        c = t.corners
        s, r = np.meshgrid(
            (np.arange(int(np.ceil(t.length / 0.25))) + 0.5) / np.ceil(t.length / 0.25),
            (np.arange(int(np.ceil(t.width / 0.25))) + 0.5) / np.ceil(t.width / 0.25),
        )
        samples = c[0] + s.reshape(-1, 1) * (c[1] - c[0]) + r.reshape(-1, 1) * (c[3] - c[0])
        distance, _ = tree.query(samples, distance_upper_bound=reach)
        seen.append(np.isfinite(distance).mean() >= share)
    return np.array(seen, bool)


def poles_in_view(
    poles: list[Pole], points: np.ndarray, reach: float = 0.1, span: float = 0.3
) -> np.ndarray:
    """Per truth pole: whether at least 3 map points within `reach` of its axis, between its
    foot and its top, cover `span` of height."""
    tree = cKDTree(points[:, :2])
    seen = []
    for p in poles:
        z = points[tree.query_ball_point(p.foot[:2], reach), 2]
        z = z[(z > p.foot[2] + 0.05) & (z < p.foot[2] + p.height + 0.05)]
        seen.append(z.size >= 3 and float(np.ptp(z)) >= span)
    return np.array(seen, bool)


def score_poles(
    truth: list[Pole], fitted: list[Pole], in_view: np.ndarray, radius: float = 0.3
) -> dict[str, float]:
    """Found share of the poles in view, false poles, horizontal position RMS and the largest
    height error of the matched poles in view."""
    pairs = _match(np.array([p.foot for p in truth]), np.array([p.foot for p in fitted]), radius)
    matched = {j for _, j in pairs}
    seen = [(i, j) for i, j in pairs if in_view[i]]
    offsets = [np.linalg.norm(truth[i].foot[:2] - fitted[j].foot[:2]) for i, j in seen]
    heights = [abs(truth[i].height - fitted[j].height) for i, j in seen]
    return {
        "in_view": int(in_view.sum()),
        "found": len(seen) / max(int(in_view.sum()), 1),
        "false": len(fitted) - len(matched),
        "position_rms": float(np.sqrt(np.mean(np.square(offsets)))) if offsets else np.nan,
        "height_max_error": float(max(heights)) if heights else np.nan,
        "height_rms": float(np.sqrt(np.mean(np.square(heights)))) if heights else np.nan,
    }


def score_tables(
    truth: list[Table], fitted: list[Table], in_view: np.ndarray, radius: float = 1.5
) -> dict[str, float]:
    """Found share of the tables in view, false tables, corner RMS (3D, corners in the layout's
    order: low edge first, counter-clockwise), and the largest tilt and azimuth errors of the
    matched tables in view."""
    pairs = _match(
        np.array([t.centre for t in truth]), np.array([t.centre for t in fitted]), radius
    )
    matched = {j for _, j in pairs}
    seen = [(i, j) for i, j in pairs if in_view[i]]
    corners = [np.sum((truth[i].corners - fitted[j].corners) ** 2, axis=1) for i, j in seen]
    tilt = [abs(truth[i].tilt_deg - fitted[j].tilt_deg) for i, j in seen]
    azimuth = [
        abs(angle_difference_deg(truth[i].azimuth_deg, fitted[j].azimuth_deg)) for i, j in seen
    ]  # noqa: E501
    return {
        "in_view": int(in_view.sum()),
        "found": len(seen) / max(int(in_view.sum()), 1),
        "false": len(fitted) - len(matched),
        "corner_rms": float(np.sqrt(np.mean(np.concatenate(corners)))) if corners else np.nan,
        "tilt_max_error": float(max(tilt)) if tilt else np.nan,
        "azimuth_max_error": float(max(azimuth)) if azimuth else np.nan,
    }


@dataclass
class TerrainTruth:
    """The simulator's ground height (ENU up) and vegetation height on a grid of cell centres."""

    x: np.ndarray  # (ny, nx) ENU east of each cell centre
    y: np.ndarray
    dtm: np.ndarray
    vegetation_height: np.ndarray

    @classmethod
    def read(cls, path: Path) -> TerrainTruth:
        with np.load(path) as f:
            dtm, veg = f["dtm"].astype(np.float64), f["vegetation_height"].astype(np.float64)
            x0, y0, cell = float(f["x0"]), float(f["y0"]), float(f["cell"])
        ny, nx = dtm.shape
        x, y = np.meshgrid(x0 + cell * (np.arange(nx) + 0.5), y0 + cell * (np.arange(ny) + 0.5))
        return cls(x, y, dtm, veg)


def sample_raster(path: Path, enu_xy: np.ndarray, frame: Frame) -> tuple[np.ndarray, Frame]:
    """The raster's values at ENU positions (NaN where nodata or outside), and the frame of the
    raster's CRS (the local frame when the raster has none)."""
    import rasterio

    with rasterio.open(path) as src:
        band = src.read(1, masked=True)
        if frame.georeferenced and src.crs is not None:
            frame = Frame.projected(frame.origin, src.crs.to_wkt())
        else:
            frame = Frame.wgs84(None)
        xy = frame.from_enu(np.c_[enu_xy, np.zeros(len(enu_xy))])
        col, row = ~src.transform * (xy[:, 0], xy[:, 1])
    row, col = np.floor(row).astype(np.int64), np.floor(col).astype(np.int64)
    inside = (row >= 0) & (row < band.shape[0]) & (col >= 0) & (col < band.shape[1])
    values = np.full(len(enu_xy), np.nan)
    data = band.filled(np.nan).astype(np.float64)
    values[inside] = data[row[inside], col[inside]]
    return values, frame


def score_raster(
    path: Path,
    truth: TerrainTruth,
    quantity: Literal["dtm", "vegetation_height"],
    frame: Frame,
    mask: np.ndarray | None = None,
    heights: Literal["ellipsoidal", "local"] = "ellipsoidal",
) -> dict[str, float]:
    """RMSE of a raster against the truth over the truth cells in `mask` (default all) that
    the raster covers, and that coverage. A georeferenced DTM holds ellipsoidal heights
    (`heights`), turned back to ENU up before comparing."""
    keep = np.ones(truth.dtm.shape, bool) if mask is None else mask
    xy = np.c_[truth.x[keep], truth.y[keep]]
    values, raster_frame = sample_raster(path, xy, frame)
    expected = getattr(truth, quantity)[keep]
    valid = np.isfinite(values)
    if quantity == "dtm" and raster_frame.georeferenced and heights == "ellipsoidal":
        coords = raster_frame.from_enu(np.c_[xy[valid], np.zeros(valid.sum())])
        coords[:, 2] = values[valid]
        values[valid] = raster_frame.to_enu(coords)[:, 2]
    error = values[valid] - expected[valid]
    return {
        "cells": int(valid.sum()),
        "coverage": float(valid.mean()) if valid.size else 0.0,
        "rmse": float(np.sqrt(np.mean(error**2))) if error.size else np.nan,
        "bias": float(np.mean(error)) if error.size else np.nan,
    }


def score_laz_pole_feet(
    path: Path, truth: list[Pole], in_view: np.ndarray, frame: Frame, radius: float = 0.3
) -> dict[str, float]:
    """Each pole in view surveyed in the LAZ's CRS: the horizontal offset of its foot from the
    middle of the LAZ's pole points around it (RMS and largest, over the poles with 3 points)."""
    import laspy

    las = laspy.read(path)
    crs = las.header.parse_crs()
    if frame.georeferenced:
        frame = Frame.projected(frame.origin, None if crs is None else crs.to_wkt())
    xyz = np.c_[las.x, las.y, las.z]
    poles = xyz[np.asarray(las.classification) == POLE_CLASS]
    tree = cKDTree(poles[:, :2]) if len(poles) else None
    offsets = []
    for p in (p for p, seen in zip(truth, in_view, strict=True) if seen):
        surveyed = frame.from_enu(p.foot)[0]
        near = [] if tree is None else tree.query_ball_point(surveyed[:2], radius)
        if len(near) >= 3:
            offsets.append(np.linalg.norm(np.median(poles[near, :2], axis=0) - surveyed[:2]))
    return {
        "poles": len(offsets),
        "rms": float(np.sqrt(np.mean(np.square(offsets)))) if offsets else np.nan,
        "max": float(max(offsets)) if offsets else np.nan,
    }
