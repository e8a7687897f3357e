"""The layout's files in an export folder: layout.geojson (WGS84), layout_utm.geojson (the
projected CRS) and layout.png; for a map without an origin, layout.geojson in the local frame,
flagged as not georeferenced."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.layout.features import Layout
from slam.layout.geojson import layout_collection, write_collection
from slam.layout.georeference import Frame, Origin
from slam.layout.picture import draw_layout

LAYOUT_FILE = "layout.geojson"
PROJECTED_FILE = "layout_utm.geojson"
PICTURE_FILE = "layout.png"


def write_layout(
    out_dir: Path,
    layout: Layout,
    origin: Origin | None,
    crs: str | None = None,
    points: np.ndarray | None = None,
    picture: bool = True,
) -> list[Path]:
    """Write the layout's files (each atomically) and return their paths. `crs` names the
    projected CRS (default: the origin's UTM zone); `points` are the map's, drawn under it in
    layout.png unless `picture` is off."""
    out_dir = Path(out_dir)
    projected = Frame.projected(origin, crs)  # an unknown CRS fails before anything is written
    written = [out_dir / LAYOUT_FILE]
    write_collection(written[0], layout_collection(layout, Frame.wgs84(origin)))
    if projected.georeferenced:
        written.append(out_dir / PROJECTED_FILE)
        write_collection(written[-1], layout_collection(layout, projected))
    if picture:
        written.append(out_dir / PICTURE_FILE)
        draw_layout(written[-1], layout, points)
    return written
