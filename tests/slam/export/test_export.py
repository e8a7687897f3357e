from __future__ import annotations

import json
from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest
import rasterio

from slam.export import classes as cls
from slam.export.exporter import ExportOptions, export_map
from slam.export.georef import Georeference
from slam.export.laz import LazWriter
from slam.export.run_map import run_map
from slam.export.synthetic import SyntheticMap
from slam.layout.geojson import read_layout
from tests.slam.export.conftest import ORIGIN, START, write_run


def enu_to_utm_via_ecef(enu: np.ndarray, origin: tuple, epsg: int) -> np.ndarray:
    """The expected place of local ENU points, by another road: the ENU axes rotated into
    ECEF by hand, then pyproj from ECEF to UTM."""
    lat, lon = np.deg2rad(origin[0]), np.deg2rad(origin[1])
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    to_ecef = pyproj.Transformer.from_crs(4979, 4978, always_xy=True)
    centre = np.array(to_ecef.transform(origin[1], origin[0], origin[2]))
    ecef = centre + enu @ np.stack([east, north, up])
    to_utm = pyproj.Transformer.from_crs(4978, epsg, always_xy=True)
    return np.column_stack(to_utm.transform(ecef[:, 0], ecef[:, 1], ecef[:, 2]))


@pytest.fixture(scope="module")
def exported(park_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("export")
    export_map(run_map(park_run), out, ExportOptions(chunk=50_000))
    return out


def test_a_known_enu_offset_lands_at_its_utm_coordinates_within_a_millimetre() -> None:
    enu = np.array([[0.0, 0.0, 0.0], [250.0, -120.0, 3.5], [-400.0, 380.0, -2.0]])
    placed = Georeference.for_run(ORIGIN, None).to_crs(enu)
    expected = enu_to_utm_via_ecef(enu, ORIGIN, 32633)
    np.testing.assert_allclose(placed, expected, atol=1e-3, rtol=0)


def test_laz_reads_back_with_crs_scale_classes_time_and_coordinates(
    exported: Path, park: SyntheticMap
) -> None:
    las = laspy.read(exported / "map.laz")
    assert las.header.version.minor == 4 and las.header.point_format.id == 6
    assert las.header.parse_crs().to_epsg() == 32633
    assert las.header.global_encoding.wkt
    np.testing.assert_array_equal(las.header.scales, [0.001] * 3)
    assert len(las.points) == len(park.points)
    # every map point at its place: match by GPS time, which is unique per point here
    stamps = START + np.arange(len(park.points)) * 1e-3
    gps = stamps - 315964800 + 18 - 1e9
    order = np.argsort(las.gps_time)
    np.testing.assert_allclose(las.gps_time[order], gps, atol=1e-5)
    expected = enu_to_utm_via_ecef(park.points.astype(np.float32).astype(np.float64), ORIGIN, 32633)
    found = np.column_stack([las.x, las.y, las.z])[order]
    assert np.abs(found - expected).max() < 1e-3
    classes = np.asarray(las.classification)[order]
    assert (classes[park.truth == cls.PANEL] == cls.PANEL).mean() > 0.98
    assert (classes[park.truth == cls.GROUND] == cls.GROUND).mean() > 0.99
    assert set(np.unique(classes)) <= set(cls.NAMES)
    np.testing.assert_array_equal(las.return_number, 1)
    lookup = las.header.vlrs.get("ClassificationLookupVlr")[0]
    assert lookup.lookups == cls.NAMES


def test_rasters_hold_the_ground_surface_and_vegetation_with_nodata_outside(
    exported: Path, park: SyntheticMap
) -> None:
    with rasterio.open(exported / "dtm.tif") as dtm, rasterio.open(exported / "dsm.tif") as dsm:
        assert dtm.crs.to_epsg() == 32633 and dtm.nodata == -9999.0
        assert dtm.res == (0.1, 0.1) and dtm.tags(ns="IMAGE_STRUCTURE")["LAYOUT"] == "COG"
        ground, top = dtm.read(1), dsm.read(1)
        assert (ground == dtm.nodata).any()  # the corners outside the rotated map
        # the cell under a local point: its easting and northing through the same transform
        probe = Georeference.for_run(ORIGIN, None).to_crs(np.array([[25.0, 15.0, 0.0]]))[0]
        row, col = dtm.index(probe[0], probe[1])
        assert abs(ground[row, col] - (probe[2] + park.slope * 25.0)) < 0.03
        panel = Georeference.for_run(ORIGIN, None).to_crs(np.array([[10.0, 5.5, 0.0]]))[0]
        row, col = dsm.index(panel[0], panel[1])
        panel_z = park.slope * 10.0 + 0.8 + (5.5 - 4.0) * np.tan(np.deg2rad(25))
        assert abs(top[row, col] - (panel[2] + panel_z)) < 0.1
    with rasterio.open(exported / "vegetation_height.tif") as veg:
        height = veg.read(1)
        grass = Georeference.for_run(ORIGIN, None).to_crs(np.array([[3.0, 2.0, 0.0]]))[0]
        bare = Georeference.for_run(ORIGIN, None).to_crs(np.array([[25.0, 2.0, 0.0]]))[0]
        assert 0.12 < height[veg.index(grass[0], grass[1])] <= 0.65
        assert height[veg.index(bare[0], bare[1])] == 0.0
    summary = json.loads((exported / "export.json").read_text())
    assert summary["georeferenced"] and summary["crs_code"] == "EPSG:32633"
    for name in ("dtm", "dsm", "vegetation_height", "intensity"):
        assert (exported / f"{name}.png").stat().st_size > 10_000


def test_a_run_without_gnss_is_exported_in_its_local_frame(
    park: SyntheticMap, tmp_path: Path
) -> None:
    run = write_run(tmp_path / "run", park, None)
    summary = export_map(run_map(run), tmp_path / "out", ExportOptions(previews=False))
    assert not summary["georeferenced"] and summary["crs"] is None
    las = laspy.read(tmp_path / "out" / "map.laz")
    assert las.header.parse_crs() is None and not las.header.global_encoding.wkt
    assert "LOCAL" in las.header.system_identifier
    local = park.points.astype(np.float32).astype(np.float64)
    assert np.abs(np.sort(np.asarray(las.x)) - np.sort(local[:, 0])).max() < 1e-3
    with rasterio.open(tmp_path / "out" / "dtm.tif") as dtm:
        assert dtm.crs is None
    assert not (tmp_path / "out" / "dtm.png").exists()


def test_a_failed_export_leaves_no_final_file(
    park_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    written = []

    def fail_on_the_second_tile(self, *args) -> None:
        written.append(1)
        if len(written) == 2:
            raise OSError("disk full")

    monkeypatch.setattr(LazWriter, "write", fail_on_the_second_tile)
    with pytest.raises(OSError, match="disk full"):
        export_map(run_map(park_run), tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_the_layout_of_the_exported_map_holds_its_tables_and_poles(
    exported: Path, park: SyntheticMap
) -> None:
    """Two rows of one 12 m table tilted 25 deg, each on three pairs of poles: found from the
    export's own classes, the feet on its ground, in WGS84 and in the UTM CRS."""
    summary = json.loads((exported / "export.json").read_text())
    assert {"layout.geojson", "layout_utm.geojson", "layout.png"} <= set(summary["layout"])
    layout, frame = read_layout(exported / "layout_utm.geojson")
    assert frame.georeferenced
    assert len(layout.tables) == 2
    for table in layout.tables:
        assert abs(table.tilt_deg - 25.0) < 1.0
        assert abs(table.length - 12.0) < 0.3
    assert len(layout.poles) == 12
    feet = np.array([pole.foot for pole in layout.poles])
    np.testing.assert_allclose(feet[:, 2], park.ground_at(feet[:, 0], feet[:, 1]), atol=0.05)
