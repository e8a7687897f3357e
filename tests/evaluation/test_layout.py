"""The layout's scores: matches, misses and false features; a raster and a LAZ against the
terrain and pole truth, in UTM."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evaluation.layout import (
    POLE_CLASS,
    TerrainTruth,
    poles_in_view,
    score_laz_pole_feet,
    score_poles,
    score_raster,
    score_tables,
    tables_in_view,
)
from slam.layout.features import Pole, table_from_corners
from slam.layout.georeference import Frame

ORIGIN = (48.3, 11.6, 480.0)


def _flat(x, y):
    return np.zeros(np.shape(x))


def _table(x0: float, lift: float = 0.0):
    c = np.array([[x0, 0, 0.8], [x0 + 12, 0, 0.8], [x0 + 12, 1.8, 1.64], [x0, 1.8, 1.64]])
    return table_from_corners(f"t{x0:g}", 0, c + [0, 0, lift], _flat)


def _poles(n: int) -> list[Pole]:
    return [Pole(f"p{k}", np.array([2.0 * k, 0.5, 0.0]), 1.0, None) for k in range(n)]


def test_pole_scores_count_misses_false_ones_and_errors() -> None:
    truth = _poles(5)
    fitted = [replace(p, foot=p.foot + [0.03, 0, 0], height=1.02) for p in truth[:4]]
    fitted.append(Pole("x", np.array([1.0, 3.0, 0.0]), 1.0, None))  # near no truth pole
    s = score_poles(truth, fitted, np.ones(5, bool))
    assert s["found"] == pytest.approx(0.8) and s["false"] == 1
    assert s["position_rms"] == pytest.approx(0.03) and s["height_max_error"] == pytest.approx(0.02)
    hidden = np.array([True, True, True, True, False])  # the missed one was not in view
    assert score_poles(truth, fitted, hidden)["found"] == 1.0


def test_table_scores_corners_tilt_and_azimuth() -> None:
    truth = [_table(0.0), _table(12.6)]
    s = score_tables(truth, [_table(0.0, lift=0.05)], np.ones(2, bool))
    assert s["found"] == 0.5 and s["false"] == 0
    assert s["corner_rms"] == pytest.approx(0.05)
    assert s["tilt_max_error"] == pytest.approx(0.0, abs=1e-9)


def test_in_view_needs_map_points_on_the_feature() -> None:
    table = _table(0.0)
    u, v = np.meshgrid(np.linspace(0, 1, 120), np.linspace(0, 1, 20))
    c = table.corners
    on_half = c[0] + (u.reshape(-1, 1) / 2) * (c[1] - c[0]) + v.reshape(-1, 1) * (c[3] - c[0])
    full = c[0] + u.reshape(-1, 1) * (c[1] - c[0]) + v.reshape(-1, 1) * (c[3] - c[0])
    assert tables_in_view([table], full).tolist() == [True]
    assert tables_in_view([table], on_half).tolist() == [False]
    pole = _poles(1)
    column = np.c_[np.zeros((8, 1)), np.full((8, 1), 0.5), np.linspace(0.3, 0.95, 8)]
    assert poles_in_view(pole, column).tolist() == [True]
    assert poles_in_view(pole, column[:2]).tolist() == [False]


@pytest.fixture
def terrain() -> TerrainTruth:
    x, y = np.meshgrid(np.arange(50) * 0.1 + 0.05, np.arange(40) * 0.1 + 0.05)
    return TerrainTruth(x, y, 0.02 * x + 0.01 * y, 0.3 + 0.1 * np.sin(x))


def _geotiff(path: Path, terrain: TerrainTruth, values, frame: Frame) -> None:
    """The truth's values on a 0.1 m grid in the frame's CRS around the truth's area."""
    import rasterio
    from rasterio.transform import from_origin

    corner = frame.from_enu(np.array([[-1.0, 5.0, 0.0]]))[0]
    transform = from_origin(corner[0], corner[1], 0.1, 0.1)
    rows, cols = 80, 80
    col, row = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    xs, ys = transform * (col.ravel(), row.ravel())
    enu = frame.to_enu(np.c_[xs, ys, np.full(xs.size, ORIGIN[2])])
    grid = values(enu[:, 0], enu[:, 1]).reshape(rows, cols).astype(np.float32)
    grid[:5] = -9999.0
    with rasterio.open(
        path, "w", driver="GTiff", height=rows, width=cols, count=1, dtype="float32",
        crs=frame.crs.to_wkt(), transform=transform, nodata=-9999.0,
    ) as dst:  # fmt: skip
        dst.write(grid, 1)


def test_a_utm_raster_is_scored_at_the_truth_cells(terrain: TerrainTruth, tmp_path: Path) -> None:
    utm = Frame.projected(ORIGIN)
    _geotiff(
        tmp_path / "dtm.tif", terrain, lambda x, y: ORIGIN[2] + 0.02 * x + 0.01 * y + 0.03, utm
    )
    s = score_raster(tmp_path / "dtm.tif", terrain, "dtm", Frame.wgs84(ORIGIN))
    assert s["rmse"] == pytest.approx(0.03, abs=0.005) and s["bias"] == pytest.approx(
        0.03, abs=0.005
    )
    assert 0.5 < s["coverage"] <= 1.0
    _geotiff(tmp_path / "veg.tif", terrain, lambda x, y: 0.3 + 0.1 * np.sin(x), utm)
    veg = score_raster(tmp_path / "veg.tif", terrain, "vegetation_height", Frame.wgs84(ORIGIN))
    assert veg["rmse"] < 0.01  # the cells differ from the truth's by up to 7 cm in place


def test_pole_feet_are_surveyed_in_the_laz(tmp_path: Path) -> None:
    import laspy

    utm = Frame.projected(ORIGIN)
    poles = _poles(3)
    rng = np.random.default_rng(0)
    enu = np.vstack(
        [p.foot + np.c_[rng.normal(0, 0.01, (20, 2)), np.linspace(0.3, 1, 20)] for p in poles]
    )
    enu[:20, 0] += 0.04  # the first pole's points 4 cm east of the truth
    xyz = utm.from_enu(enu)
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.offsets, header.scales = xyz.min(axis=0), [0.001] * 3
    header.add_crs(utm.crs)
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz.T
    las.classification = np.full(len(xyz), POLE_CLASS, np.uint8)
    las.write(tmp_path / "map.las")
    s = score_laz_pole_feet(tmp_path / "map.las", poles, np.ones(3, bool), Frame.wgs84(ORIGIN))
    assert s["poles"] == 3 and s["max"] == pytest.approx(0.04, abs=0.01)
