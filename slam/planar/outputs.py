"""The 2D commands' result files, written into a folder the command staged (see
`slam.io.output_folder`), with the effective config beside the results."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from slam.config import write_config
from slam.io.json_report import write_json
from slam.outputs.ply import write_map_ply
from slam.planar.layers import LayerResult, LayersConfig, TrackedObject
from slam.planar.map2d import Map2dConfig, Map2dResult
from slam.planar.occupancy import write_map_server
from slam.planar.plots import plot_layers, plot_map2d, plot_occupancy, plot_room
from slam.planar.room import Room, RoomConfig


def write_map2d(result: Map2dResult, config: Map2dConfig, out: Path) -> dict[str, Any]:
    """map2d.png, map2d.pgm + map2d.yaml (map_server), occupancy.png, map2d_points.ply,
    map2d.json (counts, clustering scores, grid) and config.yaml."""
    kept = result.scan_map.points[~result.noise]
    write_map_ply(out / "map2d_points.ply", np.column_stack([kept, np.zeros(len(kept))]), None)
    pgm, meta = write_map_server(
        out / "map2d", result.grid, config.occupied_thresh, config.free_thresh
    )
    plot_map2d(result.scan_map.points, result.noise, result.track, out / "map2d.png")
    plot_occupancy(result.grid, config.occupied_thresh, config.free_thresh, out / "occupancy.png")
    write_config(config, out / "config.yaml")
    rows, cols = result.grid.hits.shape
    report = {
        "counts": result.scan_map.counts
        | {"map_points": int(len(result.noise)), "noise": int(result.noise.sum())},
        "scores": result.scores,
        "occupancy": {
            "image": pgm.name,
            "yaml": meta.name,
            "resolution_m": result.grid.resolution,
            "cells": [int(cols), int(rows)],
            "origin": result.grid.origin.tolist(),
        },
        "odometry_poses": len(result.track),
        "seconds": result.seconds,
    }
    write_json(out / "map2d.json", report)
    return report


def write_room(
    points: np.ndarray, room: Room, config: RoomConfig, counts: dict[str, Any], out: Path
) -> dict[str, Any]:
    """room.json (walls, gaps, corners, dimensions), walls.csv, room_filled.csv (every return and
    the fill points, marked), room.png and config.yaml."""
    a, b = room.dimensions
    report = {
        "dimensions_m": [a, b],
        "area_m2": room.area,
        "corners": room.corners,
        "walls": [w.to_dict() for w in room.walls],
        "lines": [seg.to_dict() for seg in room.lines],
        "filled_points": int(len(room.filled)),
        "counts": counts,
    }
    write_json(out / "room.json", report)
    header = "x1,y1,x2,y2,length_m,angle_deg,inliers,rmse_m,gap_m"
    walls = [
        [
            *w.segment.ends.ravel(),
            w.segment.length,
            w.segment.line.angle_deg,
            w.inliers,
            w.rmse,
            sum(g1 - g0 for g0, g1 in w.gaps),
        ]
        for w in room.walls
    ]
    np.savetxt(out / "walls.csv", walls, delimiter=",", header=header, comments="", fmt="%.6f")
    filled = np.vstack(
        [
            np.column_stack([points, np.zeros(len(points))]),
            np.column_stack([room.filled, np.ones(len(room.filled))]),
        ]
    )
    np.savetxt(
        out / "room_filled.csv",
        filled,
        delimiter=",",
        header="x,y,filled",
        comments="",
        fmt=["%.5f", "%.5f", "%d"],
    )
    plot_room(points, room, out / "room.png")
    write_config(config, out / "config.yaml")
    return report


def write_layers(
    cloud: np.ndarray,
    layers: list[LayerResult],
    objects: list[TrackedObject],
    config: LayersConfig,
    out: Path,
) -> dict[str, Any]:
    """layers.json (per layer: wall, circles, placement; per object: extent over the layers and
    radii), objects.csv, cloud.ply (the cleaned stacked cloud), layers.png and config.yaml."""
    report = {
        "layers": [
            {
                "height": layer.height,
                "points": int(len(layer.points)),
                "wall": None
                if layer.wall is None
                else {
                    "normal": layer.wall.normal,
                    "offset_m": layer.wall.offset,
                    "angle_deg": layer.wall.angle_deg,
                    "rmse_m": layer.wall_rmse,
                },
                "placement": None
                if layer.placement is None
                else {
                    "pose": layer.placement.pose,
                    "rmse_m": layer.placement.rmse,
                    "matched": layer.placement.matched,
                },
                "circles": [
                    {"centre": c.centre, "radius_m": c.radius, "rmse_m": c.rmse, "points": c.points}
                    for c in layer.circles
                ],
            }
            for layer in layers
        ],
        "objects": [obj.to_dict() for obj in objects],
        "points": int(len(cloud)),
    }
    write_json(out / "layers.json", report)
    rows = [
        [
            k,
            *o.to_dict()["centre"],
            min(o.heights),
            max(o.heights),
            len(o.heights),
            o.max_radius,
            float(np.median(o.radii)),
        ]
        for k, o in enumerate(objects)
    ]
    np.savetxt(
        out / "objects.csv",
        np.array(rows).reshape(-1, 8),
        delimiter=",",
        header="object,x,y,height_from,height_to,layers,max_radius_m,median_radius_m",
        comments="",
        fmt=["%d"] + ["%.5f"] * 4 + ["%d"] + ["%.5f"] * 2,
    )
    write_map_ply(out / "cloud.ply", cloud, None)
    plot_layers(layers, objects, out / "layers.png")
    write_config(config, out / "config.yaml")
    return report
