"""`slam export`'s work: a run's map streamed through the tiles once, each tile classified,
georeferenced, appended to map.laz and added to the rasters; then the rasters, their previews,
the as-built layout and export.json. The terrain model comes from the cells' lowest returns,
gathered while the map is sorted into tiles, and from the returns near them, gathered in a
second pass over the tiles. Memory is bounded by the chunk, one tile with its
margin, the raster grids and the terrain grid.

Every file is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slam.export import classes as cls
from slam.export.georef import Georeference
from slam.export.layout_points import LayoutPoints
from slam.export.laz import LazWriter, gps_time, is_unix_time, las_header
from slam.export.preview import render_preview
from slam.export.rasters import NODATA, RASTERS, RasterGrid, SurfaceRasters, write_cog
from slam.export.run_map import RunMap
from slam.export.segment import SegmentConfig, segment_tile
from slam.export.terrain import GroundBand, LowGrid
from slam.export.tile_store import TileStore, records, xyz
from slam.io.atomic import atomic_path
from slam.outputs.ply import map_ply_count, read_map_ply_chunks

Progress = Callable[[int, int], None]
BarFactory = Callable[[str, str], Progress]
EXPORT_JSON = "export.json"


@dataclass(frozen=True)
class ExportOptions:
    crs: str | None = None  # None: the UTM zone of the run's GNSS origin
    cell: float = 0.1  # m, raster cell
    chunk: int = 1_000_000  # points read at a time
    previews: bool = True
    segment: SegmentConfig = field(default_factory=SegmentConfig)


def _no_bar(description: str, unit: str) -> Progress:
    return lambda done, total: None


@dataclass
class _Survey:
    """What one pass over the map tells before the work: its extent, tiles and stamps."""

    count: int
    lower: np.ndarray
    upper: np.ndarray
    has_intensity: bool
    has_time: bool
    unix_time: bool


def _survey(source: RunMap, options: ExportOptions, update: Progress) -> _Survey:
    count = map_ply_count(source.ply)
    chunks = max(1, -(-count // options.chunk))
    lower, upper = np.full(3, np.inf), np.full(3, -np.inf)
    has_intensity = has_time = True
    first_time = np.inf
    for n, (points, intensity, time) in enumerate(read_map_ply_chunks(source.ply, options.chunk)):
        lower, upper = np.minimum(lower, points.min(axis=0)), np.maximum(upper, points.max(axis=0))
        has_intensity &= intensity is not None
        has_time &= time is not None
        if time is not None and time.size:
            first_time = min(first_time, float(np.nanmin(time)))
        update(n + 1, chunks)
    if count == 0:
        lower = upper = np.zeros(3)
    unix = has_time and is_unix_time(np.array([first_time]))
    return _Survey(count, lower, upper, has_intensity, has_time, unix)


def _crs_box(
    georef: Georeference, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The export-CRS box around the local box `lower`-`upper`: its edges sampled (the
    projection bends straight lines slightly), a metre added each side."""
    t = np.linspace(0.0, 1.0, 33)
    ring = [
        np.c_[lower[0] + t * (upper[0] - lower[0]), np.full_like(t, y)]
        for y in (lower[1], upper[1])
    ] + [
        np.c_[np.full_like(t, x), lower[1] + t * (upper[1] - lower[1])]
        for x in (lower[0], upper[0])
    ]
    xy = np.concatenate(ring)
    corners = np.concatenate([np.c_[xy, np.full(len(xy), z)] for z in (lower[2], upper[2])])
    mapped = georef.to_crs(corners)
    return mapped.min(axis=0) - 1.0, mapped.max(axis=0) + 1.0


def export_map(
    source: RunMap,
    out: Path,
    options: ExportOptions | None = None,
    bar: BarFactory | None = None,
) -> dict[str, Any]:
    """Write map.laz, the rasters (with previews) and export.json into `out`; returns what
    export.json holds."""
    options = options or ExportOptions()
    bar = bar or _no_bar
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    georef = Georeference.for_run(source.origin, options.crs)
    survey = _survey(source, options, bar("reading the map", "chunks"))
    crs_lower, crs_upper = _crs_box(georef, survey.lower, survey.upper)
    grid = RasterGrid.covering(crs_lower, crs_upper, options.cell)
    rasters = SurfaceRasters(grid)
    c = options.segment
    header = las_header(georef, crs_lower, survey.unix_time)
    class_counts = dict.fromkeys(cls.NAMES, 0)
    structure = LayoutPoints(survey.count)
    with tempfile.TemporaryDirectory(prefix=".export-", dir=out) as scratch:
        store = TileStore(Path(scratch) / "tiles.bin", c.tiling)
        lows = LowGrid(survey.lower, survey.upper, c.terrain.cell)
        try:
            sorting = bar("sorting into tiles", "chunks")
            chunks = max(1, -(-survey.count // options.chunk))
            for n, (points, intensity, time) in enumerate(
                read_map_ply_chunks(source.ply, options.chunk)
            ):
                store.add(records(points, intensity, time))
                lows.add(points)
                sorting(n + 1, chunks)
            band = GroundBand(lows, c.terrain)
            del lows
            for key in store.keys:
                band.add(xyz(store.tile(key)))
            ground = band.model()
            del band
            tiles = bar("classifying and writing", "tiles")
            with atomic_path(out / "map.laz") as tmp, LazWriter(tmp, header) as laz:
                for n, key in enumerate(store.keys):
                    context, own = store.with_margin(key)
                    local = xyz(context)
                    core = np.zeros(len(context), bool)
                    core[:own] = True
                    seen = context["intensity"].astype(np.float64) if survey.has_intensity else None
                    part = segment_tile(local, seen, core, ground, c)
                    mine = context[:own]
                    placed = georef.to_crs(local[:own])
                    intensity = None if seen is None else seen[:own]
                    stamps = gps_time(mine["time"], survey.unix_time) if survey.has_time else None
                    laz.write(placed, intensity, stamps, part.classes)
                    rasters.add(placed, part.height, part.classes, intensity)
                    structure.add(local[:own], part.height, part.classes)
                    for code, k in zip(*np.unique(part.classes, return_counts=True), strict=True):
                        class_counts[int(code)] += int(k)
                    tiles(n + 1, len(store.keys))
        finally:
            store.close()
    layers = rasters.layers()
    del rasters
    written = _write_rasters(out, layers, grid, georef, options.previews, bar("rasters", "files"))
    layout = [p.name for p in structure.write(out, source.origin, options.crs, options.previews)]
    summary = _summary(source, georef, options, survey, header, class_counts, written, layout)
    with atomic_path(out / EXPORT_JSON) as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _write_rasters(
    out: Path,
    layers: dict[str, np.ndarray],
    grid: RasterGrid,
    georef: Georeference,
    previews: bool,
    update: Progress,
) -> dict[str, dict[str, Any]]:
    where = georef.crs.name if georef.crs is not None else "local frame, not georeferenced"
    written = {}
    for n, name in enumerate(RASTERS):
        values = layers.pop(name)
        write_cog(out / f"{name}.tif", values, grid, georef.crs)
        entry: dict[str, Any] = {"file": f"{name}.tif", "nodata": NODATA, "cell": grid.cell}
        if previews:
            render_preview(out / f"{name}.png", name, values, grid, f"{name} ({where})")
            entry["preview"] = f"{name}.png"
        written[name] = entry
        update(n + 1, len(RASTERS))
    return written


def _summary(
    source: RunMap,
    georef: Georeference,
    options: ExportOptions,
    survey: _Survey,
    header: Any,
    class_counts: dict[int, int],
    rasters: dict[str, dict[str, Any]],
    layout: list[str],
) -> dict[str, Any]:
    notes = []
    if not georef.georeferenced:
        notes.append(
            "the run had no GNSS: coordinates are the run's local frame, not georeferenced"
        )
    if not survey.has_time:
        notes.append("map.ply has no per-point time: GPS time is 0")
    elif not survey.unix_time:
        notes.append("the stamps are not Unix times: GPS time holds them as recorded (s)")
    notes.append("return number 1 of 1: a map point merges returns of many scans")
    return {
        "georeferenced": georef.georeferenced,
        "crs": None if georef.crs is None else georef.crs.name,
        "crs_code": None if georef.crs is None else georef.crs.to_string(),
        "origin": None
        if source.origin is None
        else dict(zip(("latitude", "longitude", "altitude"), source.origin, strict=True)),
        "run_frame": source.frame,
        "heights": "WGS84 ellipsoidal height (m)" if georef.georeferenced else "local z (m)",
        "points": survey.count,
        "laz": {
            "file": "map.laz",
            "scale": [float(s) for s in header.scales],
            "offset": [float(o) for o in header.offsets],
            "gps_time": "adjusted standard GPS time (s)"
            if survey.unix_time
            else "seconds as stamped",
        },
        "classes": {
            str(code): {"name": name, "points": class_counts[code]}
            for code, name in cls.NAMES.items()
        },
        "rasters": rasters,
        "layout": layout,
        "tile": options.segment.tile,
        "notes": notes,
    }
