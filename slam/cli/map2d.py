"""`slam map2d`: a LaserScan + odometry bag to a 2D map, DBSCAN-denoised, and an occupancy grid."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from slam.cli.common import ConfigOption, ForceOption, console, reports_errors
from slam.cli.progress import progress_bar
from slam.config import load_model
from slam.errors import SlamError
from slam.io.output_folder import output
from slam.planar.map2d import Map2dConfig, build_map2d
from slam.planar.outputs import write_map2d

EXAMPLES = """
[bold]Examples[/]

  slam map2d scout.bag --out maps/scout/
  slam map2d scout.bag --scan /front/scan --odom /odometry/filtered --out maps/scout/
  slam map2d scout.bag --trajectory runs/scout/trajectory_tum.txt --eps 0.2 --out maps/tuned/
"""


def _laser_pose(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise SlamError(f"--laser-pose {text!r}: give x,y,yaw (m, m, rad)") from None
    return (x, y, yaw)


@reports_errors
def map2d(
    paths: Annotated[list[Path], typer.Argument(help="Bag (ROS1, ROS2 folder, MCAP).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the results.")],
    scan: Annotated[
        str | None, typer.Option("--scan", help="LaserScan topic (default: found by type).")
    ] = None,
    odom: Annotated[
        str | None, typer.Option("--odom", help="Odometry topic (default: found by type).")
    ] = None,
    trajectory: Annotated[
        Path | None,
        typer.Option(help="TUM/KITTI trajectory to place the scans with, instead of --odom."),
    ] = None,
    laser_pose: Annotated[
        str | None,
        typer.Option(help="The scanner on the robot: x,y,yaw in the odometry's body frame."),
    ] = None,
    eps: Annotated[float | None, typer.Option(help="DBSCAN eps, m (the study: 0.3).")] = None,
    min_samples: Annotated[
        int | None, typer.Option(help="DBSCAN min_samples (the study: 10).")
    ] = None,
    denoise: Annotated[
        bool | None, typer.Option("--denoise/--no-denoise", help="Drop DBSCAN's noise.")
    ] = None,
    resolution: Annotated[
        float | None, typer.Option(help="Occupancy grid cell, m (default 0.05).")
    ] = None,
    config: ConfigOption = None,
    force: ForceOption = False,
) -> None:
    """A 2D map from LaserScan + odometry: DBSCAN-denoised, scored, and an occupancy grid.

    Every return goes to the map frame with the odometry interpolated at its beam's own time;
    invalid ranges (NaN, inf, outside \\[range_min, range_max]) are dropped and counted; DBSCAN
    noise is removed and the clustering scored (silhouette, Calinski-Harabasz, Davies-Bouldin).

    Writes map2d.png (the map, transparent, noise in red), map2d.pgm + map2d.yaml (map_server),
    occupancy.png, map2d_points.ply, map2d.json (counts and scores) and config.yaml.
    """
    cfg = load_model(
        Map2dConfig,
        config,
        scan_topic=scan,
        odom_topic=odom,
        trajectory=trajectory,
        laser_pose=_laser_pose(laser_pose),
        denoise=denoise,
        resolution=resolution,
        dbscan={"eps": eps, "min_samples": min_samples},
    )
    inputs = [*paths, *(p for p in (cfg.trajectory, config) if p is not None)]  # also --config's
    with output(out, "map2d", inputs, force) as staging:
        with progress_bar("scans to the map") as update:
            result = build_map2d(paths, cfg, update)
        report = write_map2d(result, cfg, staging)
    c, s = report["counts"], report["scores"]
    console.print(
        f"{c['scans']} scans, {c['valid']} of {c['beams']} beams valid, "
        f"{c['outside_odometry']} outside the odometry; {c['noise']} noise points of "
        f"{c['map_points']}; {s['clusters']} clusters, silhouette {s['silhouette']:.3f}, "
        f"Calinski-Harabasz {s['calinski_harabasz']:.1f}, Davies-Bouldin {s['davies_bouldin']:.3f}",
        highlight=False,
    )
    console.print(f"wrote {out}/ (map2d.png, map2d.pgm, map2d.yaml, map2d.json, ...)")


map2d.__doc__ = (map2d.__doc__ or "") + "\n\n" + EXAMPLES
