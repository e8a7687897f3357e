"""`slam simulate`: a solar-park drive as a bag, with its ground truth."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from rich.table import Table

from slam.cli.common import ForceOption, console, reports_errors
from slam.cli.progress import progress_bar
from slam.errors import SlamError
from slam.io.output_folder import output
from slam.sim.config import sim_config
from slam.sim.simulation import simulate as run_simulation

EXAMPLES = """
[bold]Examples[/]

  slam simulate sim/                                   [dim]# the thesis row: 130 m, low vegetation[/]
  slam simulate sim/ --vegetation high --seconds 30 --stats
  slam simulate loop/ --scenario serpentine --format ros2 --columns 2048
  slam simulate sim/ --config my_park.yaml --seed 3
  slam simulate field/ --scenario serpentine --corridors 3 --turn spot --terrain hillside --rough 0.015
"""

FORMATS = {
    "ros1": "ros1",
    "ros2": "ros2-sqlite3",
    "ros2-sqlite3": "ros2-sqlite3",
    "ros2-mcap": "ros2-mcap",
    "mcap": "ros2-mcap",
}


def _print_stats(stats: dict[str, Any]) -> None:
    table = Table(
        "class",
        "all",
        *stats["range_bins"],
        header_style="bold",
        title="returns by class and range",
    )
    for name, fraction in stats["fraction"].items():
        by_range = stats["fraction_by_range"][name]
        table.add_row(name, f"{fraction:.1%}", *(f"{v:.1%}" for v in by_range))
    table.add_row(
        "[dim]returns[/]", f"{stats['returns']}", *(str(n) for n in stats["returns_by_range"])
    )
    console.print(table)


@reports_errors
def simulate(
    out_dir: Annotated[
        Path,
        typer.Argument(
            help="Folder for run.bag (or run/), reference_tum.txt, labels.npz, gnss_truth.csv, meta.json, rows.geojson, layout_truth.geojson, terrain_truth.npz."
        ),
    ],
    scenario: Annotated[
        Literal["row", "serpentine"] | None,
        typer.Option(help="Drive: one corridor, or corridors joined by turns."),
    ] = None,
    vegetation: Annotated[
        Literal["none", "low", "high"] | None, typer.Option(help="Vegetation level.")
    ] = None,
    walkers: Annotated[
        int | None, typer.Option(min=0, help="People walking the corridors and headlands.")
    ] = None,
    vehicles: Annotated[
        int | None, typer.Option(min=0, help="Other mowers driving the free corridors.")
    ] = None,
    seconds: Annotated[
        float | None, typer.Option(min=0.2, help="Duration (default: the whole scenario).")
    ] = None,
    columns: Annotated[int | None, typer.Option(help="LiDAR columns: 512, 1024 or 2048.")] = None,
    beams: Annotated[
        Literal[32, 64, 128] | None, typer.Option(help="LiDAR beams (default 64).")
    ] = None,
    rate: Annotated[
        Literal[10, 20] | None, typer.Option(help="LiDAR sweeps per second (default 10).")
    ] = None,
    terrain: Annotated[
        Literal["flat", "hillside"] | None,
        typer.Option(help="Ground: flat, or a hillside (6% along the rows, 4% across)."),
    ] = None,
    rough: Annotated[
        float | None,
        typer.Option(
            min=0.0,
            max=0.02,
            help="Mower vibration: roll and pitch amplitude (rad) at 3-7 Hz, and a bounce.",
        ),
    ] = None,
    turn: Annotated[
        Literal["uturn", "spot"] | None,
        typer.Option(help="Row ends: U-turn arcs, or a zero-turn mower's spins in place."),
    ] = None,
    corridors: Annotated[
        int | None,
        typer.Option(min=2, help="Serpentine: corridors driven before returning over the start."),
    ] = None,
    speed: Annotated[
        float | None, typer.Option(min=0.1, max=2.0, help="Cruising speed (m/s, default 0.9).")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Random seed (the scene and all noise).")] = None,
    bag_format: Annotated[
        str | None, typer.Option("--format", help="ros1, ros2 (sqlite3) or ros2-mcap.")
    ] = None,
    gnss: Annotated[
        Literal["park", "open"] | None,
        typer.Option(
            help="GNSS quality model: park (degrades near panels) or open (RTK throughout)."
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option("--config", "-c", help="YAML simulator config (see configs/simulator/)."),
    ] = None,
    workers: Annotated[
        int, typer.Option(min=0, help="Processes for the LiDAR sweeps (0: one per core).")
    ] = 0,
    stats: Annotated[
        bool, typer.Option("--stats", help="Print label statistics by class and range.")
    ] = False,
    force: ForceOption = False,
) -> None:
    """Simulate a drive through a solar park: a bag any ROS tool opens, and its exact truth.

    The bag holds Ouster-style PointCloud2 (x, y, z, intensity, t, reflectivity, ring, ambient, range),
    IMU and NavSatFix messages; beside it the LiDAR's true pose (TUM), the class of every point, the
    true antenna position and simulated fix quality of every epoch, meta.json, and rows.geojson (the rows as a WGS84 polygon, for `--gnss-dropout region:`).
    """
    if bag_format is not None and bag_format not in FORMATS:
        raise SlamError(f"--format {bag_format}: choose ros1, ros2 or ros2-mcap")
    cfg = sim_config(
        config,
        {
            "drive.scenario": scenario,
            "vegetation.level": vegetation,
            "movers.walkers": walkers,
            "movers.vehicles": vehicles,
            "drive.seconds": seconds,
            "lidar.columns": columns,
            "lidar.beams": beams,
            "lidar.rate_hz": rate,
            "ground.terrain": terrain,
            "drive.vibration": rough,
            "drive.turn": turn,
            "drive.corridors": corridors,
            "drive.speed": speed,
            "seed": seed,
            "format": FORMATS.get(bag_format or "", None),
            "gnss.model": gnss,
        },
    )
    n_workers = workers or min(2, os.cpu_count() or 1)
    inputs = [config] if config else []
    with (
        output(out_dir, "simulate", inputs, force) as staging,
        progress_bar("simulating") as update,
    ):
        result = run_simulation(cfg, staging, progress=update, workers=n_workers)
    q = result.gnss_quality
    console.print(
        f"wrote [bold]{out_dir / result.bag.name}[/]: {result.scans} scans, {result.imu} IMU samples, {result.gnss} fixes "
        f"(fixed {q['fixed']}, float {q['float']}, single {q['single']}, none {q['none']}), {result.duration:.1f} s",
        highlight=False,
    )
    if stats:
        _print_stats(result.stats.as_dict())


simulate.__doc__ = (simulate.__doc__ or "") + "\n\n" + EXAMPLES
