"""Everything `slam run` writes, each file atomically, run.json last (its presence says the run
finished): trajectories (TUM), the map (PLY + JSON + top-down picture), the graph (g2o), the
effective config, the run report and, with `output.export`, the GIS files in export/. The map is
written and drawn in pieces (slam/outputs/map_stream.py), never held whole."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig, write_config
from slam.geometry.trajectory import Trajectory
from slam.heap import return_freed_heap
from slam.io.json_report import write_json
from slam.io.trajectory_files import write_tum
from slam.loops.factor import closure_information
from slam.mapper import MapperResult
from slam.outputs.degeneracy_plot import render_degeneracy
from slam.outputs.gnss_used import GNSS_USED, write_gnss_used
from slam.outputs.map_json import write_map_json
from slam.outputs.map_stream import write_map_stream
from slam.outputs.ply import read_map_ply_chunks
from slam.outputs.topdown import render_topdown
from slam.peak_memory import peak_rss_mb

CHUNK = 1_000_000  # map points drawn at a time


def trajectory(stamps: np.ndarray, poses: np.ndarray, name: str) -> Trajectory:
    return Trajectory(stamps, poses[:, :3, 3], Rotation.from_matrix(poses[:, :3, :3]), None, name)


def closure_links(result: MapperResult) -> dict[str, np.ndarray]:
    """Accepted and rejected loop closures as segments between their nodes' optimized positions."""
    if result.loops is None:
        return {}
    xy = result.poses[:, :2, 3]
    links = {
        "loop closure": [(xy[c.i], xy[c.j]) for c in result.loops.accepted],
        "rejected closure": [(xy[r.i], xy[r.j]) for r in result.loops.rejected],
    }
    return {name: np.array(pairs) for name, pairs in links.items() if pairs}


def write_outputs(
    result: MapperResult, config: SlamConfig, out: Path, report: dict[str, Any]
) -> None:
    """Write the run's files into `out`; the seconds spent per output go into run.json."""
    out.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    write_tum(trajectory(result.stamps, result.poses, "slam"), out / "trajectory_tum.txt")
    write_tum(trajectory(result.stamps, result.odometry, "odometry"), out / "odometry_tum.txt")
    closures = [
        (c.i, c.j, c.relative, closure_information(c, config.loops))
        for c in (result.loops.accepted if result.loops is not None else [])
    ]
    result.graph.write_g2o(out / "graph.g2o", result.poses, closures)
    write_config(config, out / "config.yaml")
    if result.gnss is not None:
        write_gnss_used(out / GNSS_USED, result.gnss.measurements if result.frame == "enu" else [])
    seconds["trajectories"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    extent = write_map_stream(
        out / "map.ply",
        result.submaps,
        result.poses,
        result.stamps,
        config.output.map_voxel_size,
        scratch=out,
    )
    write_map_json(
        out / "map.json",
        frame=result.frame,
        origin=result.origin,
        voxel_size=config.output.map_voxel_size,
        points=extent,
        extra={"submaps": len(result.submaps), "trajectory": "trajectory_tum.txt"},
    )
    seconds["map"] = time.perf_counter() - t0
    return_freed_heap()  # the tiles' small blocks, before the pictures' large arrays
    if config.output.export:
        from slam.export.exporter import ExportOptions, export_map  # only here: its libraries
        from slam.export.run_map import RunMap

        t0 = time.perf_counter()
        advanced = config.output.advanced
        options = ExportOptions(
            advanced.export_crs, advanced.export_cell, previews=config.output.plots
        )
        export_map(RunMap(out / "map.ply", result.frame, result.origin), out / "export", options)
        seconds["export"] = time.perf_counter() - t0
    if config.output.plots:
        t0 = time.perf_counter()
        render_topdown(
            out / "map_topdown.png",
            lambda: ((p, i) for p, i, _ in read_map_ply_chunks(out / "map.ply", CHUNK)),
            result.poses[:, :2, 3],
            title=f"Map from above ({result.frame} frame, optimized trajectory)",
            cell=config.output.advanced.topdown_cell,
            extra_tracks={"odometry": result.odometry[:, :2, 3]},
            links=closure_links(result),
        )
        seconds["topdown"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        render_degeneracy(
            out / "degeneracy.png",
            result.stamps,
            result.poses[:, :2, 3],
            result.degeneracy,
            config.odometry.advanced.degeneracy_threshold,
        )
        seconds["degeneracy"] = time.perf_counter() - t0
    report = dict(report)
    report["seconds"] = {
        **report.get("seconds", {}),
        **{f"write_{k}": v for k, v in seconds.items()},
    }
    report["peak_memory_mb"] = {
        **report.get("peak_memory_mb", {}),
        "outputs": round(peak_rss_mb(), 1),
    }
    write_json(out / "run.json", report)
