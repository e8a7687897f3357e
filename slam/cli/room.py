"""`slam room`: a room's walls, gaps and dimensions from 2D scans by RANSAC line fitting."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from slam.cli.common import ConfigOption, ForceOption, console, reports_errors
from slam.config import load_model
from slam.errors import SlamError
from slam.io.output_folder import check_output, output
from slam.planar.laser_input import scans_from
from slam.planar.outputs import write_room
from slam.planar.room import RoomConfig, fit_room

EXAMPLES = """
[bold]Examples[/]

  slam room scan.csv --out rooms/lab/                     [dim]# a YDLIDAR export[/]
  slam room scan1.csv scan2.csv scan3.csv --out rooms/lab/ [dim]# several scans, one place[/]
  slam room lab.bag --topic /scan --grouping quadrant_median --selection extent --out rooms/lab/
"""


@reports_errors
def room(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            help="Scans from one place: CSV files (angle in degrees, distance in mm, as the "
            "YDLIDAR software exports) or bags (every LaserScan message)."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")],
    topic: Annotated[
        str | None, typer.Option(help="LaserScan topic of a bag (default: found by type).")
    ] = None,
    grouping: Annotated[
        str | None,
        typer.Option(
            help="quadrant (the study), quadrant_median (fit each sector's far half) or "
            "sequential (general sequential RANSAC)."
        ),
    ] = None,
    selection: Annotated[
        str | None,
        typer.Option(
            help="Model choice: inliers (the study's undeveloped), extent (developed: the widest "
            "x-y extent) or rmse."
        ),
    ] = None,
    inlier_distance: Annotated[float | None, typer.Option(help="m (default 0.03).")] = None,
    min_gap: Annotated[
        float | None, typer.Option(help="m without returns reported as a gap (default 0.10).")
    ] = None,
    config: ConfigOption = None,
    force: ForceOption = False,
) -> None:
    """A room's walls, gaps and dimensions from 2D scans, by RANSAC line fitting.

    Polar to Cartesian ((0, 0) returns dropped), one RANSAC wall line per group (iterations for
    p = 0.99), walls cut at their corners; stretches of a wall that returned nothing (glass,
    occlusion) are filled with the fitted segment.

    Writes room.json (walls: ends, length, angle, gaps; corners; dimensions; area), walls.csv,
    room_filled.csv, room.png and config.yaml.
    """
    cfg = load_model(
        RoomConfig,
        config,
        grouping=grouping,
        selection=selection,
        inlier_distance=inlier_distance,
        min_gap=min_gap,
    )
    read = [*inputs, *([config] if config else [])]
    check_output(out, "room", read, force)
    scans = list(scans_from(inputs, topic))
    if not scans:
        raise SlamError(f"{inputs[0]}: no scans")
    points = np.concatenate([p for _, p in scans])
    try:
        fitted = fit_room(points, cfg)
    except ValueError as exc:
        raise SlamError(f"{inputs[0]}: {exc}") from exc
    counts = {"scans": len(scans), "points": int(len(points))}
    with output(out, "room", read, force) as staging:
        report = write_room(points, fitted, cfg, counts, staging)
    a, b = report["dimensions_m"]
    gaps = sum(len(w["gaps"]) for w in report["walls"])
    console.print(
        f"room {a:.3f} x {b:.3f} m ({report['area_m2']:.2f} m²) from {len(points)} returns in "
        f"{len(scans)} scans; walls "
        + ", ".join(f"{w['length_m']:.3f} m" for w in report["walls"])
        + f"; {gaps} gaps filled",
        highlight=False,
    )
    console.print(f"wrote {out}/ (room.json, walls.csv, room_filled.csv, room.png)")


room.__doc__ = (room.__doc__ or "") + "\n\n" + EXAMPLES
