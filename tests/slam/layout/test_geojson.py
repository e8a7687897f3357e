"""The layout's GeoJSON in WGS84, UTM and the local frame: written atomically, read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slam.errors import SlamError
from slam.export.georef import utm_crs
from slam.layout.build import build_layout
from slam.layout.geojson import read_layout
from slam.layout.georeference import Frame
from slam.layout.output import write_layout
from tests.slam.layout.synthetic_park import ground, synthetic_park

ORIGIN = (48.3, 11.6, 480.0)


@pytest.fixture(scope="module")
def layout():
    park = synthetic_park(rows=2, tables=2)
    return build_layout(park.points, park.panel, park.pole, ground), park.points


def _all_enu(layout) -> np.ndarray:
    return np.vstack(
        [t.corners for t in layout.tables]
        + [p.foot for p in layout.poles]
        + [r.points for r in layout.rows]
    )


def test_wgs84_and_utm_come_back_to_enu_within_a_millimetre(layout, tmp_path: Path) -> None:
    fitted, points = layout
    written = write_layout(tmp_path, fitted, ORIGIN, points=points)
    assert [p.name for p in written] == ["layout.geojson", "layout_utm.geojson", "layout.png"]
    for path in written[:2]:
        back, frame = read_layout(path)
        assert frame.georeferenced
        assert np.abs(_all_enu(back) - _all_enu(fitted)).max() < 1e-3
        assert [t.id for t in back.tables] == [t.id for t in fitted.tables]
        assert [p.table for p in back.poles] == [p.table for p in fitted.poles]
    wgs = json.loads(written[0].read_text())
    lon, lat, _ = wgs["features"][0]["geometry"]["coordinates"][0][0]
    assert abs(lat - ORIGIN[0]) < 0.01 and abs(lon - ORIGIN[1]) < 0.01
    utm = json.loads(written[1].read_text())
    assert utm["properties"]["crs"] == "EPSG:32632" == utm["crs"]["properties"]["name"]
    assert not list(tmp_path.glob(".*partial*"))


def test_without_an_origin_the_local_frame_is_flagged(layout, tmp_path: Path) -> None:
    fitted, _ = layout
    written = write_layout(tmp_path, fitted, None)
    assert [p.name for p in written] == ["layout.geojson", "layout.png"]
    collection = json.loads(written[0].read_text())
    assert collection["properties"]["georeferenced"] is False
    assert "not georeferenced" in collection["properties"]["crs"]
    coords = collection["features"][0]["geometry"]["coordinates"][0][0]
    assert np.allclose(coords, fitted.tables[0].corners[0], atol=1e-4)


def test_a_crs_by_name_and_a_bad_one() -> None:
    assert Frame.projected(ORIGIN, "EPSG:25832").name == "EPSG:25832"
    assert utm_crs(-33.9, 18.4).to_epsg() == 32734
    with pytest.raises(SlamError, match="EPSG:999999"):
        Frame.projected(ORIGIN, "EPSG:999999")
    with pytest.raises(SlamError, match="not a projected CRS"):
        Frame.projected(ORIGIN, "EPSG:4326")
