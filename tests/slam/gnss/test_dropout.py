from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from slam.errors import SlamError
from slam.gnss.dropout import GnssDropout, parse_dropout
from slam.sim.regions import rows_region, write_rows_region

# a unit square of degrees with a hole, and a second square apart
SQUARE = [[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.0]]]
HOLE = [[4.0, 4.0], [4.0, 6.0], [6.0, 6.0], [6.0, 4.0], [4.0, 4.0]]
FAR = [[[20.0, 20.0], [30.0, 20.0], [30.0, 30.0], [20.0, 30.0], [20.0, 20.0]]]


def geojson(tmp_path: Path, obj: object, name: str = "area.geojson") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(obj))
    return path


def polygon(coordinates: list) -> dict:
    return {"type": "Polygon", "coordinates": coordinates}


def feature(geometry: dict | None) -> dict:
    return {"type": "Feature", "properties": {}, "geometry": geometry}


def at(t: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixes at times t, all at the same place (time rules ignore it)."""
    t = np.array(t)
    return t, np.full(t.shape, 48.3), np.full(t.shape, 11.6)


def test_time_window_is_half_open() -> None:
    rule = parse_dropout("time:30-90")
    assert rule.name == "time:30-90"
    np.testing.assert_array_equal(
        rule.dropped(*at([-1.0, 0.0, 29.9, 30.0, 60.0, 89.99, 90.0, 500.0])),
        [False, False, False, True, True, True, False, False],
    )


def test_time_window_to_the_end_and_decimals() -> None:
    np.testing.assert_array_equal(
        parse_dropout("time:12.5-").dropped(*at([12.4, 12.5, 1e6])), [False, True, True]
    )
    np.testing.assert_array_equal(
        parse_dropout(" time: .5 - 1.5 ").dropped(*at([0.4, 0.5, 1.49, 1.5])),
        [False, True, True, False],
    )


def test_periodic_has_gnss_first_then_the_outage() -> None:
    rule = parse_dropout("periodic:60/30")
    t = [0.0, 29.9, 30.0, 59.9, 60.0, 89.9, 90.0, 125.0]
    np.testing.assert_array_equal(
        rule.dropped(*at(t)), [False, False, True, True, False, False, True, False]
    )
    # 10 s with GNSS, 50 s without
    np.testing.assert_array_equal(
        parse_dropout("periodic:60/50").dropped(*at([5.0, 10.0, 59.0, 65.0])),
        [False, True, True, False],
    )


def test_periodic_phase_shifts_the_pattern_later() -> None:
    rule = parse_dropout("periodic:60/30@10")
    t = [0.0, 5.0, 9.9, 10.0, 39.9, 40.0, 69.9, 70.0]
    np.testing.assert_array_equal(
        rule.dropped(*at(t)), [True, True, True, False, False, True, True, False]
    )


def test_region_drops_inside_and_keep_drops_outside_honouring_holes(tmp_path: Path) -> None:
    path = geojson(tmp_path, polygon([SQUARE[0], HOLE]))
    lat = np.array([2.0, 5.0, 15.0, 8.0, np.nan])  # inside, in the hole, outside, inside, none
    lon = np.array([2.0, 5.0, 15.0, 9.5, np.nan])
    t = np.zeros(5)
    region = parse_dropout(f"region:{path}")
    keep = parse_dropout(f"keep:{path}")
    np.testing.assert_array_equal(region.dropped(t, lat, lon), [True, False, False, True, False])
    np.testing.assert_array_equal(keep.dropped(t, lat, lon), [False, True, True, False, False])


def test_coordinates_are_lon_lat(tmp_path: Path) -> None:
    # a thin strip: lon 0-10, lat 0-1
    strip = polygon([[[0.0, 0.0], [10.0, 0.0], [10.0, 1.0], [0.0, 1.0], [0.0, 0.0]]])
    rule = parse_dropout(f"region:{geojson(tmp_path, strip)}")
    np.testing.assert_array_equal(
        rule.dropped(np.zeros(2), np.array([0.5, 5.0]), np.array([5.0, 0.5])), [True, False]
    )


def test_relative_paths_are_from_the_current_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    geojson(tmp_path, polygon(SQUARE), "rows.geojson")
    monkeypatch.chdir(tmp_path)
    rule = parse_dropout("region:rows.geojson")
    assert rule.dropped(np.zeros(1), np.array([1.0]), np.array([1.0])).tolist() == [True]


def test_multipolygon_feature_collection_and_geometry_collection(tmp_path: Path) -> None:
    lat = np.array([5.0, 25.0, 15.0, 5.0])
    lon = np.array([5.0, 25.0, 15.0, 2.0])
    t = np.zeros(4)
    documents = {
        "multi": {"type": "MultiPolygon", "coordinates": [[SQUARE[0], HOLE], FAR]},
        "collection": {
            "type": "FeatureCollection",
            "features": [
                feature(polygon([SQUARE[0], HOLE])),
                feature(None),
                feature({"type": "Point", "coordinates": [15.0, 15.0]}),
                feature(polygon(FAR)),
            ],
        },
        "geometries": feature(
            {"type": "GeometryCollection", "geometries": [polygon([SQUARE[0], HOLE]), polygon(FAR)]}
        ),
    }
    for name, document in documents.items():
        rule = parse_dropout(f"region:{geojson(tmp_path, document, name + '.geojson')}")
        np.testing.assert_array_equal(
            rule.dropped(t, lat, lon), [False, True, False, True], err_msg=name
        )


def test_unclosed_ring_is_closed(tmp_path: Path) -> None:
    open_ring = [[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]]
    rule = parse_dropout(f"region:{geojson(tmp_path, polygon(open_ring))}")
    assert rule.dropped(np.zeros(1), np.array([5.0]), np.array([5.0])).tolist() == [True]


def test_union_reasons_and_counts(tmp_path: Path) -> None:
    path = geojson(tmp_path, polygon(SQUARE))
    dropout = GnssDropout.from_specs(["time:10-20", f"region:{path}", "time:10-20"])
    assert dropout
    assert dropout.specs == ["time:10-20", f"region:{path}"]
    t = np.array([0.0, 15.0, 15.0, 30.0, 30.0])
    lat = np.array([50.0, 50.0, 5.0, 5.0, 50.0])
    lon = np.array([50.0, 50.0, 5.0, 5.0, 50.0])
    np.testing.assert_array_equal(dropout.dropped(t, lat, lon), [False, True, True, True, False])
    # a fix dropped by both rules is counted for the first one
    assert dropout.reasons(t, lat, lon) == [
        None,
        "time:10-20",
        "time:10-20",
        f"region:{path}",
        None,
    ]
    assert dropout.counts(t, lat, lon) == {"time:10-20": 2, f"region:{path}": 1}


def test_empty_dropout_drops_nothing() -> None:
    dropout = GnssDropout.from_specs([])
    assert not dropout
    assert dropout.specs == []
    assert dropout.dropped(*at([0.0, 1.0])).tolist() == [False, False]
    assert dropout.reasons(*at([0.0])) == [None]
    assert dropout.counts(*at([0.0])) == {}


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("foo:1", "unknown GNSS dropout 'foo:1' (expected time:A-B"),
        ("time", "unknown GNSS dropout 'time'"),
        ("", "unknown GNSS dropout ''"),
        ("time:30", "'time:30': expected time:A-B"),
        ("time:a-b", "'time:a-b': expected time:A-B"),
        ("time:-5-10", "'time:-5-10': expected time:A-B"),
        ("time:90-30", "'time:90-30': start 90 s is not before end 30 s"),
        ("time:30-30", "'time:30-30': start 30 s is not before end 30 s"),
        ("periodic:60", "'periodic:60': expected periodic:P/D"),
        ("periodic:60/x", "'periodic:60/x': expected periodic:P/D"),
        ("periodic:60/30@", "'periodic:60/30@': expected periodic:P/D"),
        (
            "periodic:20/30",
            "'periodic:20/30': the outage of 30 s is longer than the period of 20 s",
        ),
        ("periodic:0/0", "'periodic:0/0': the period must be positive"),
        ("periodic:60/0", "'periodic:60/0': the outage must be positive"),
        ("region:", "'region:': no file given"),
        ("keep: ", "'keep:': no file given"),
    ],
)
def test_bad_specs_are_named(spec: str, message: str) -> None:
    with pytest.raises(SlamError) as info:
        parse_dropout(spec)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def _bad(tmp_path: Path, content: str | object) -> Path:
    path = tmp_path / "bad.geojson"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"type": "Polygon", "coordinates": [', "not valid JSON (line 1"),
        ({"type": "FeatureCollection", "features": []}, "no Polygon or MultiPolygon"),
        (feature({"type": "Point", "coordinates": [1, 2]}), "no Polygon or MultiPolygon"),
        ([1, 2], "the file is not a GeoJSON object"),
        ({"type": "Circle"}, "unknown GeoJSON type 'Circle'"),
        ({"type": "Polygon"}, "has no 'coordinates' list"),
        ({"type": "FeatureCollection"}, "has no 'features' list"),
        (polygon([]), "(Polygon) has no rings"),
        (
            polygon([[[0, 0], [1, 0], [0, 0]]]),
            "the file (Polygon), ring 0 has 3 positions (a ring needs at least 4",
        ),
        (
            {"type": "FeatureCollection", "features": [feature(polygon([SQUARE[0], HOLE[:3]]))]},
            "feature 0's geometry (Polygon), ring 1 has 3 positions",
        ),
        (
            {"type": "MultiPolygon", "coordinates": [SQUARE, [[[0, 0], [1, 0]]]]},
            "(MultiPolygon), polygon 1, ring 0 has 2 positions",
        ),
        (polygon([[[0, 0], [1, 0], [1], [0, 0]]]), "has a position that is not [lon, lat]"),
        (polygon([[[0, 0], [1, 0], ["a", 1], [0, 0]]]), "not [lon, lat] numbers"),
        (
            polygon([[[0, 0], [500000, 0], [500000, 5e6], [0, 0]]]),
            "outside [-180, 180] x [-90, 90]",
        ),
    ],
)
def test_bad_files_are_named(tmp_path: Path, content: str | object, message: str) -> None:
    path = _bad(tmp_path, content)
    for kind in ("region", "keep"):
        with pytest.raises(SlamError) as info:
            parse_dropout(f"{kind}:{path}")
        text = str(info.value)
        assert text.startswith(f"GNSS dropout '{kind}:{path}': {path}: "), text
        assert message in text
        assert "\n" not in text


def test_missing_file_and_folder_are_named(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.geojson"
    with pytest.raises(SlamError, match=r"nowhere\.geojson: no such file"):
        parse_dropout(f"region:{missing}")
    with pytest.raises(SlamError, match="is a folder"):
        parse_dropout(f"keep:{tmp_path}")


def small_meta() -> dict:
    """Three rows 4.5 m apart, two tables each, panels 1.8 m deep, in the simulator's format."""
    return {
        "origin": {"lat": 48.3, "lon": 11.6, "alt": 480.0},
        "layout": {
            "rows_y": [0.0, 4.5, 9.0],
            "row_spacing": 4.5,
            "tables_x": [[0.0, 12.0], [12.6, 24.6]],
            "panel_edges_y": [[-0.9, 0.9], [3.6, 5.4], [8.1, 9.9]],
        },
    }


def enu(east: list[float], north: list[float]) -> tuple[np.ndarray, np.ndarray]:
    lat, lon, _ = pymap3d.enu2geodetic(
        np.array(east), np.array(north), np.zeros(len(east)), 48.3, 11.6, 480.0
    )
    return np.asarray(lat), np.asarray(lon)


def test_rows_region_covers_rows_and_corridors_but_not_the_headlands(tmp_path: Path) -> None:
    path = geojson(tmp_path, rows_region(small_meta()), "rows.geojson")
    rule = parse_dropout(f"region:{path}")
    # corridor middle, between tables, last table end less 1 cm, 2 m before the first table,
    # 1 m after the last table, 0.4 and 0.6 m beyond the outermost panel edges (margin 0.5 m)
    east = [12.3, 12.3, 24.59, -2.0, 25.6, 5.0, 5.0, 5.0, 5.0]
    north = [2.25, 6.75, 4.5, 2.25, 2.25, -1.3, -1.5, 10.3, 10.5]
    lat, lon = enu(east, north)
    np.testing.assert_array_equal(
        rule.dropped(np.zeros(len(east)), lat, lon),
        [True, True, True, False, False, True, False, True, False],
    )


def test_rows_region_reads_a_list_origin_and_writes_atomically(tmp_path: Path) -> None:
    meta = small_meta()
    dict_region = rows_region(meta)
    meta["origin"] = [48.3, 11.6, 480.0]
    assert rows_region(meta) == dict_region
    ring = dict_region["features"][0]["geometry"]["coordinates"][0]
    assert len(ring) == 5 and ring[0] == ring[-1]
    assert ring[0][0] == pytest.approx(11.6) and ring[0][1] < 48.3  # [lon, lat], south-west corner

    meta_path = tmp_path / "meta.json"
    meta_path.write_text(json.dumps(small_meta()))
    out = tmp_path / "out" / "rows.geojson"
    write_rows_region(meta_path, out)
    assert json.loads(out.read_text()) == json.loads(json.dumps(dict_region))
    assert [p.name for p in out.parent.iterdir()] == ["rows.geojson"]


def test_write_rows_region_names_a_bad_meta(tmp_path: Path) -> None:
    with pytest.raises(SlamError, match="meta.json: no such file"):
        write_rows_region(tmp_path / "meta.json", tmp_path / "rows.geojson")
    bad = tmp_path / "meta.json"
    bad.write_text(json.dumps({"origin": [48.3, 11.6]}))
    with pytest.raises(SlamError, match="not a simulator meta.json"):
        write_rows_region(bad, tmp_path / "rows.geojson")
    assert not (tmp_path / "rows.geojson").exists()


def _crossing_reference(rings: list[list[list[float]]], lon: np.ndarray, lat: np.ndarray):
    """An independent point-in-polygon test: matplotlib's crossing count, outer ring minus holes."""
    from matplotlib.path import Path as MplPath

    points = np.c_[lon, lat]
    outer, *holes = (MplPath(np.array(ring)).contains_points(points) for ring in rings)
    return outer & ~np.any(holes, axis=0) if holes else outer


def test_area_agrees_with_a_crossing_count_off_the_edges(tmp_path: Path) -> None:
    rng = np.random.default_rng(26)
    angle = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    radius = 4.0 * (1 + 0.2 * np.sin(7 * angle))
    outer = np.c_[5 + radius * np.cos(angle), 5 + radius * np.sin(angle)].tolist()
    holes = [  # well inside the outer ring, as a park's are
        [[x, y], [x, y + 0.5], [x + 1.0, y + 0.5], [x + 1.0, y], [x, y]]
        for x in (3.0, 4.25, 5.5)
        for y in (3.5, 4.75, 6.0)
    ]
    rings = [[*outer, outer[0]], *holes]
    rule = parse_dropout(f"region:{geojson(tmp_path, polygon(rings))}")
    lon, lat = rng.uniform(0, 10, (2, 100_000))
    inside = rule.dropped(np.zeros(lon.size), lat, lon)
    np.testing.assert_array_equal(inside, _crossing_reference(rings, lon, lat))
    assert 0.3 < inside.mean() < 0.7  # both answers well represented


def test_a_fix_on_an_edge_is_outside(tmp_path: Path) -> None:
    path = geojson(tmp_path, polygon([SQUARE[0], HOLE]))
    # on the outer ring's four sides and a corner, on the hole's sides, and one inside
    lon = np.array([5.0, 0.0, 5.0, 10.0, 10.0, 5.0, 5.0, 2.0])
    lat = np.array([0.0, 5.0, 10.0, 5.0, 10.0, 4.0, 6.0, 2.0])
    t = np.zeros(lon.size)
    on_edge = [False] * 7 + [True]
    np.testing.assert_array_equal(parse_dropout(f"region:{path}").dropped(t, lat, lon), on_edge)
    np.testing.assert_array_equal(
        parse_dropout(f"keep:{path}").dropped(t, lat, lon), np.logical_not(on_edge)
    )
