"""The Scout Mini study's pipeline: LaserScan + odometry to a 2D map, DBSCAN noise removal with
the clustering scores the study reported, and an occupancy grid for map_server."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from frontends.builtin.dbscan import Dbscan, DbscanConfig
from slam.errors import SlamError
from slam.io.bag_source import LASERSCAN, BagSource
from slam.io.records import Scan
from slam.io.trajectory_files import read_trajectory
from slam.planar.laser_input import bag_laser_scans, bag_odometry
from slam.planar.occupancy import OccupancyGrid, build_grid
from slam.planar.scan_map import ScanMap, project_scans
from slam.planar.track import PlanarTrack

Progress = Callable[[int, int], None]


class Map2dConfig(BaseModel):
    """What `slam map2d` does; written next to its results as config.yaml."""

    model_config = ConfigDict(extra="forbid")
    scan_topic: str | None = Field(None, description="LaserScan topic (default: found by type)")
    odom_topic: str | None = Field(None, description="Odometry topic (default: found by type)")
    trajectory: Path | None = Field(
        None, description="TUM or KITTI trajectory to use instead of the bag's odometry"
    )
    laser_pose: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="the scanner in the odometry's body frame: x, y (m), yaw (rad)"
    )
    max_odometry_gap: float = Field(
        0.5, gt=0, description="s; beams between poses farther apart are dropped"
    )
    denoise: bool = Field(True, description="drop DBSCAN's noise points")
    dbscan: DbscanConfig = Field(default_factory=DbscanConfig)
    resolution: float = Field(0.05, gt=0, description="m per occupancy cell")
    hit_probability: float = Field(0.55, gt=0.5, lt=1, description="what a return says of its cell")
    miss_probability: float = Field(
        0.49, gt=0, lt=0.5, description="what a ray crossing a cell says of it"
    )
    occupied_thresh: float = Field(0.65, gt=0, lt=1)
    free_thresh: float = Field(0.196, gt=0, lt=1)
    chunk_rays: int = Field(200_000, ge=1000, description="beams projected together")


@dataclass
class Map2dResult:
    scan_map: ScanMap
    noise: np.ndarray  # mask over scan_map.points
    scores: dict[str, Any]
    grid: OccupancyGrid
    track: PlanarTrack
    seconds: dict[str, float]


def build_map2d(
    paths: list[Path], config: Map2dConfig, progress: Progress | None = None
) -> Map2dResult:
    """Read the bag twice, streaming: the odometry (small) first, then the scans."""
    seconds: dict[str, float] = {}
    started = time.perf_counter()
    with BagSource(paths) as source:
        if config.trajectory is not None:
            try:
                track = PlanarTrack.from_trajectory(read_trajectory(config.trajectory))
            except ValueError as exc:
                raise SlamError(str(exc)) from exc
        else:
            track = bag_odometry(source, config.odom_topic)
        topic = source.find_topic((LASERSCAN,), config.scan_topic, "--scan")
        total = sum(c.msgcount for c in source.connections(topic))

        def counted():
            for k, rays in enumerate(bag_laser_scans(source, topic), 1):
                if progress is not None and (k % 20 == 0 or k == total):
                    progress(k, total)
                yield rays

        scan_map = project_scans(
            counted(),
            track,
            np.array(config.laser_pose),
            config.max_odometry_gap,
            config.chunk_rays,
        )
    if len(scan_map.points) == 0:
        raise SlamError(
            f"{paths[0]}: no return falls within the odometry "
            f"({scan_map.counts['outside_odometry']} beams outside it)"
        )
    seconds["projection"] = time.perf_counter() - started
    t = time.perf_counter()
    dbscan = Dbscan(config.dbscan)
    cloud = np.column_stack([scan_map.points, np.zeros(len(scan_map.points))]).astype(np.float64)
    noise = ~dbscan.keep(Scan(0.0, cloud)) if config.denoise else np.zeros(len(cloud), bool)
    scores = dbscan.scores(cloud)
    seconds["dbscan"] = time.perf_counter() - t
    t = time.perf_counter()
    grid = build_grid(
        scan_map.points,
        scan_map.origins,
        ~noise,
        config.resolution,
        config.hit_probability,
        config.miss_probability,
    )
    seconds["occupancy"] = time.perf_counter() - t
    return Map2dResult(scan_map, noise, scores, grid, track, seconds)
