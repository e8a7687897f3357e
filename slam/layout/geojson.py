"""The layout as a GeoJSON FeatureCollection in one Frame, and back.

Tables are Polygons (their four corners, low edge first, closed), poles Points (their foot), rows
LineStrings; coordinates are 3D (the third is the ellipsoidal height, or ENU up in the local
frame). Every feature carries its ENU geometry and its fit quality in its properties too.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from slam.errors import SlamError
from slam.io.atomic import atomic_path
from slam.layout.features import Layout, Pole, RowLine, Table
from slam.layout.georeference import Frame

CONVENTIONS = {
    "frame": "local ENU at the origin: x east, y north, z up (m)",
    "tilt_deg": "angle of the panel plane from level",
    "azimuth_deg": "bearing of the panel's facing direction, clockwise from north (180 = south)",
    "corners": "low edge first (corners 0-1), then the high edge (2-3), counter-clockwise",
    "low_edge_height": "m above the ground under the low edge's midpoint",
    "high_edge_height": "m above the ground under the high edge's midpoint",
    "pole height": "m from the foot (the axis on the ground) to the pole's top",
}


def _round(values: np.ndarray, digits: int) -> list:
    return np.round(np.asarray(values, dtype=np.float64), digits).tolist()


def _digits(frame: Frame) -> int:
    return 9 if frame.georeferenced and frame.crs is None else 4  # 1e-9 deg ~ 0.1 mm


def _table_feature(table: Table, frame: Frame) -> dict[str, Any]:
    ring = frame.from_enu(table.corners[[0, 1, 2, 3, 0]])
    ring[:, 2] = np.round(ring[:, 2], 4)
    return {
        "type": "Feature",
        "id": table.id,
        "geometry": {"type": "Polygon", "coordinates": [_round(ring, _digits(frame))]},
        "properties": {
            "kind": "table",
            "id": table.id,
            "row": table.row,
            "tilt_deg": round(table.tilt_deg, 3),
            "azimuth_deg": round(table.azimuth_deg, 3),
            "length": round(table.length, 3),
            "width": round(table.width, 3),
            "low_edge_height": round(table.low_edge_height, 3),
            "high_edge_height": round(table.high_edge_height, 3),
            "corners_enu": _round(table.corners, 4),
            "quality": table.quality,
        },
    }


def _pole_feature(pole: Pole, frame: Frame) -> dict[str, Any]:
    foot = frame.from_enu(pole.foot)[0]
    return {
        "type": "Feature",
        "id": pole.id,
        "geometry": {"type": "Point", "coordinates": _round(foot, _digits(frame))},
        "properties": {
            "kind": "pole",
            "id": pole.id,
            "height": round(pole.height, 3),
            "table": pole.table,
            "foot_enu": _round(pole.foot, 4),
            "quality": pole.quality,
        },
    }


def _row_feature(row: RowLine, frame: Frame) -> dict[str, Any]:
    return {
        "type": "Feature",
        "id": f"row{row.row}",
        "geometry": {
            "type": "LineString",
            "coordinates": _round(frame.from_enu(row.points), _digits(frame)),
        },
        "properties": {
            "kind": "row",
            "row": row.row,
            "tables": row.tables,
            "points_enu": _round(row.points, 4),
            "quality": row.quality,
        },
    }


def layout_collection(
    layout: Layout, frame: Frame, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The FeatureCollection; its properties name the CRS, the origin and the conventions."""
    collection: dict[str, Any] = {
        "type": "FeatureCollection",
        "properties": {
            "georeferenced": frame.georeferenced,
            "crs": frame.name,
            "origin": None if frame.origin is None else list(frame.origin),
            "conventions": CONVENTIONS,
            **(extra or {}),
        },
        "features": [_table_feature(t, frame) for t in layout.tables]
        + [_pole_feature(p, frame) for p in layout.poles]
        + [_row_feature(r, frame) for r in layout.rows],
    }
    if frame.georeferenced and frame.crs is not None:
        # not RFC 7946 (WGS84 only), but what QGIS and GDAL read a projected GeoJSON's CRS from
        collection["crs"] = {"type": "name", "properties": {"name": frame.name}}
    return collection


def write_collection(path: Path, collection: dict[str, Any]) -> None:
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(json.dumps(collection, indent=1) + "\n", encoding="utf-8")


def read_layout(path: Path) -> tuple[Layout, Frame]:
    """A layout file back, its geometry taken from the coordinates (not the ENU properties)."""
    path = Path(path)
    try:
        collection = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SlamError(f"{path}: not a readable GeoJSON file ({exc.__class__.__name__})") from exc
    props = collection.get("properties") or {}
    origin = props.get("origin")
    origin = None if origin is None else tuple(float(v) for v in origin)
    crs = props.get("crs")
    frame = (
        Frame.wgs84(origin)
        if origin is None or crs == "EPSG:4326"
        else Frame.projected(origin, crs)
    )
    layout = Layout()
    for feature in collection.get("features", []):
        p, geometry = feature["properties"], feature["geometry"]
        coords = np.asarray(
            geometry["coordinates"][0] if geometry["type"] == "Polygon" else geometry["coordinates"]
        )
        enu = frame.to_enu(coords)
        if p["kind"] == "table":
            layout.tables.append(
                Table(
                    p["id"],
                    p["row"],
                    enu[:4],
                    p["tilt_deg"],
                    p["azimuth_deg"],
                    p["length"],
                    p["width"],
                    p["low_edge_height"],
                    p["high_edge_height"],
                    p["quality"],
                )  # fmt: skip
            )
        elif p["kind"] == "pole":
            layout.poles.append(Pole(p["id"], enu[0], p["height"], p["table"], p["quality"]))
        elif p["kind"] == "row":
            layout.rows.append(RowLine(p["row"], enu, p["tables"], p["quality"]))
    return layout, frame
