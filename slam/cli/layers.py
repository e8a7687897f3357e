"""`slam layers`: 2D scans at known heights stacked into 3D; the wall and the objects on it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from slam.cli.common import ConfigOption, ForceOption, console, reports_errors
from slam.config import load_model
from slam.errors import SlamError
from slam.io.output_folder import check_output, output
from slam.planar.laser_input import is_numeric_row, scans_from
from slam.planar.layers import LayersConfig, analyse_layers
from slam.planar.outputs import write_layers

EXAMPLES = """
[bold]Examples[/]

  slam layers layer_*.csv --height-step 0.01 --out nests/wall1/      [dim]# 0, 1, 2 ... cm[/]
  slam layers house.bag --heights heights.txt --wall-map walls.csv --out nests/house/
  slam layers a.csv b.csv c.csv --heights 0.50,0.55,0.60 --object-distance 0.015 --out nests/
"""


def layer_heights(heights: str | None, step: float | None, start: float, count: int) -> list[float]:
    """One height per scan: a comma-separated list or a file of one per line, else a step."""
    if heights is not None and step is not None:
        raise SlamError("give --heights or --height-step, not both")
    if heights is None:
        if step is None:
            raise SlamError("the scans' heights are needed: --heights or --height-step")
        return [start + k * step for k in range(count)]
    source = Path(heights)
    text = source.read_text() if source.is_file() else heights
    try:
        values = [float(v) for v in text.replace("\n", ",").split(",") if v.strip()]
    except ValueError:
        raise SlamError(f"--heights {heights!r}: not a list of numbers (m)") from None
    if len(values) != count:
        raise SlamError(f"--heights: {len(values)} heights for {count} scans")
    return values


def read_wall_map(path: Path) -> np.ndarray:
    """Wall segments, one x1,y1,x2,y2 (m) per row; a header row is allowed."""
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and ln[0] != "#"]
    except OSError as exc:
        raise SlamError(f"{path}: not a readable wall map ({exc})") from exc
    rows = [ln.split(",") for ln in lines]
    if rows and not is_numeric_row(rows[0]):
        rows = rows[1:]
    if not rows or any(len(r) != 4 or not is_numeric_row(r) for r in rows):
        raise SlamError(f"{path}: a wall map has rows of 4 numbers: x1,y1,x2,y2 (m)")
    return np.array([[float(v) for v in r] for r in rows])


@reports_errors
def layers(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            help="One scan per layer: CSV files (YDLIDAR: degrees, mm) or a bag's "
            "LaserScan messages in order."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")],
    heights: Annotated[
        str | None,
        typer.Option(help="Height of each scan, m: comma-separated, or a file with one per line."),
    ] = None,
    height_step: Annotated[
        float | None, typer.Option(help="Scans at --height-start + k x this, m.")
    ] = None,
    height_start: Annotated[float, typer.Option(help="Height of the first scan, m.")] = 0.0,
    topic: Annotated[str | None, typer.Option(help="LaserScan topic of a bag.")] = None,
    wall_map: Annotated[
        Path | None,
        typer.Option(help="Known walls (CSV x1,y1,x2,y2): each layer is placed on them by ICP."),
    ] = None,
    object_distance: Annotated[
        float | None, typer.Option(help="L: objects stand out from the wall by more, m (0.010).")
    ] = None,
    voxel: Annotated[float | None, typer.Option(help="Voxel downsampling, m (0: off).")] = None,
    config: ConfigOption = None,
    force: ForceOption = False,
) -> None:
    """2D scans at known heights into 3D: the wall and the round objects on it, per layer.

    Stack the layers into a 3D cloud (optionally placed on a known wall map by ICP), clean it
    (voxel, statistical outliers); per layer fit the wall line (RANSAC, least RMSE), take the
    points farther than L from it as objects and fit a circle to each; link the circles over the
    layers into objects with their extent in height.

    Writes layers.json, objects.csv, cloud.ply, layers.png and config.yaml.
    """
    cfg = load_model(LayersConfig, config, object_distance=object_distance, voxel=voxel)
    read = [*inputs, *(p for p in (wall_map, config) if p is not None)]
    if heights is not None and Path(heights).is_file():
        read.append(Path(heights))
    check_output(out, "layers", read, force)
    scans = list(scans_from(inputs, topic))
    if not scans:
        raise SlamError(f"{inputs[0]}: no scans")
    z = layer_heights(heights, height_step, height_start, len(scans))
    walls = read_wall_map(wall_map) if wall_map is not None else None
    cloud, results, objects = analyse_layers([p for _, p in scans], z, cfg, walls)
    with output(out, "layers", read, force) as staging:
        write_layers(cloud, results, objects, cfg, staging)
    console.print(
        f"{len(results)} layers from {z[0]:.3f} to {z[-1]:.3f} m, {len(cloud)} points; "
        f"{len(objects)} objects: "
        + ", ".join(
            f"r {o.max_radius * 1000:.1f} mm over {min(o.heights):.3f}-{max(o.heights):.3f} m"
            for o in objects
        ),
        highlight=False,
    )
    console.print(f"wrote {out}/ (layers.json, objects.csv, cloud.ply, layers.png)")


layers.__doc__ = (layers.__doc__ or "") + "\n\n" + EXAMPLES
