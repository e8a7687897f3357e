"""GeoJSON areas of a simulated park, for GNSS dropout studies on simulator bags.

`rows_region` covers the rows and the corridors between them, so that
`--gnss-dropout region:rows.geojson` leaves GNSS only at the row ends (the headlands), the thesis
case. The simulator's world is local ENU at `meta["origin"]`; GeoJSON is WGS84 [lon, lat].
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pymap3d

from slam.errors import SlamError
from slam.io.atomic import atomic_path

MARGIN_Y = 0.5  # m beyond the outermost panel edges; none in x, where the headland GNSS begins


def rows_region(meta: dict[str, Any]) -> dict[str, Any]:
    """A FeatureCollection with one Polygon from the first table's start to the last table's end
    in x, and from the lowest to the highest panel edge of all rows (plus `MARGIN_Y`) in y."""
    layout = meta["layout"]
    x0 = min(float(a) for a, _ in layout["tables_x"])
    x1 = max(float(b) for _, b in layout["tables_x"])
    edges = [float(v) for edge in layout["panel_edges_y"] for v in edge]
    y0, y1 = min(edges) - MARGIN_Y, max(edges) + MARGIN_Y
    lat0, lon0, alt0 = _origin(meta["origin"])
    ring = []
    for east, north in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)):  # counter-clockwise
        lat, lon, _ = pymap3d.enu2geodetic(east, north, 0.0, lat0, lon0, alt0)
        ring.append([float(lon), float(lat)])
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {
                    "name": "rows",
                    "enu_x": [x0, x1],
                    "enu_y": [y0, y1],
                    "origin": [lat0, lon0, alt0],
                },
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            }
        ],
    }


def _origin(origin: Any) -> tuple[float, float, float]:
    """meta.json writes the origin as {lat, lon, alt}; a [lat, lon, alt] list is read too."""
    if isinstance(origin, dict):
        return float(origin["lat"]), float(origin["lon"]), float(origin.get("alt", 0.0))
    lat, lon, *alt = origin
    return float(lat), float(lon), float(alt[0]) if alt else 0.0


def write_rows_region(meta_path: Path, out: Path) -> None:
    """Write `rows_region` of a simulator's meta.json to `out`, never leaving a partial file."""
    meta_path = Path(meta_path)
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise SlamError(f"{meta_path}: no such file") from exc
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SlamError(
            f"{meta_path}: not a readable JSON file ({exc.__class__.__name__})"
        ) from exc
    try:
        region = rows_region(meta)
    except (KeyError, TypeError, ValueError) as exc:
        raise SlamError(
            f"{meta_path}: not a simulator meta.json (no usable origin and layout: {exc!r})"
        ) from exc
    with atomic_path(Path(out)) as tmp:
        tmp.write_text(json.dumps(region, indent=2) + "\n", encoding="utf-8")
