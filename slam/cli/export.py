"""`slam export`: a run's map as GIS files, a classified georeferenced LAZ and GeoTIFF rasters."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from slam.cli.common import ForceOption, console, reports_errors
from slam.cli.progress import progress_bars
from slam.export.exporter import ExportOptions, export_map
from slam.export.georef import Georeference
from slam.export.run_map import run_map
from slam.io.output_folder import output

EXAMPLES = """
[bold]Examples[/]

  slam export runs/park/ --out gis/park/
  slam export runs/park/ --out gis/park/ --crs EPSG:25832      [dim]# ETRS89 / UTM 32N[/]
  slam export runs/park/ --out gis/park/ --cell 0.25 --no-previews
"""


@reports_errors
def export(
    run: Annotated[Path, typer.Argument(help="A `slam run` output folder (map.ply, map.json).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the GIS files.")],
    crs: Annotated[
        str | None,
        typer.Option(
            help="Projected CRS in metres, e.g. EPSG:32633 (default: the UTM zone of the run's "
            "GNSS origin; a run without GNSS stays in its local frame)."
        ),
    ] = None,
    cell: Annotated[float, typer.Option(min=0.01, help="Raster cell (m).")] = 0.1,
    previews: Annotated[
        bool, typer.Option("--previews/--no-previews", help="Write a PNG beside each raster.")
    ] = True,
    force: ForceOption = False,
) -> None:
    """Export a run's map for GIS tools (QGIS, CloudCompare, PDAL, GDAL).

    Writes map.laz (LAS 1.4, classes: 2 ground, 3/4/5 low/medium/high vegetation, 64 panel,
    65 pole), dtm.tif, dsm.tif, vegetation_height.tif and intensity.tif (cloud-optimised
    GeoTIFFs) with PNG previews, and export.json (CRS, classes, notes).
    """
    source = run_map(run)
    Georeference.for_run(source.origin, crs)  # a bad --crs stops here, before any work
    options = ExportOptions(crs=crs, cell=cell, previews=previews)
    with output(out, "export", [run], force) as staging, progress_bars() as bar:
        summary = export_map(source, staging, options, bar)
    where = summary["crs"] or "the run's local frame (not georeferenced)"
    console.print(
        f"exported {summary['points']} points in {where}; wrote {out}/ (map.laz, dtm.tif, "
        "dsm.tif, vegetation_height.tif, intensity.tif, export.json)",
        highlight=False,
    )


export.__doc__ = (export.__doc__ or "") + "\n\n" + EXAMPLES
