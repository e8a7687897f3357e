"""The park as built, as the simulator knows it: every table, pole and row line in the layout's
GeoJSON (layout_truth.geojson, WGS84 at the simulator's origin), and the ground and vegetation
height on a 0.1 m grid (terrain_truth.npz): what a fitted layout and the rasters are scored
against."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.io.atomic import atomic_path
from slam.layout.features import Layout, Pole, RowLine, table_from_corners
from slam.layout.geojson import layout_collection, write_collection
from slam.layout.georeference import Frame
from slam.sim.scene import Scene

LAYOUT_TRUTH_FILE = "layout_truth.geojson"
TERRAIN_TRUTH_FILE = "terrain_truth.npz"
TERRAIN_CELL = 0.1  # m
POLE_TOP_BELOW_PANEL = 0.05  # m: where the raycaster ends a pole under its panel


def scene_layout(scene: Scene) -> Layout:
    """Tables (ids r<row>t<table>), poles (r<row>p<line>-<k>, line 0 the southern one) and row
    lines of the scene, their heights above the rough ground."""

    def ground(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return scene.height(np.c_[x, y])

    layout = Layout()
    for r, row in enumerate(scene.rows):
        ids = []
        line_points = []
        for k in range(row.table_x0.size):
            x = np.array([row.table_x0[k], row.table_x1[k], row.table_x1[k], row.table_x0[k]])
            y = np.array([row.y_low, row.y_low, row.y_high, row.y_high])
            corners = np.c_[x, y, scene.panel_z(row, np.full(4, k), x, y)]
            table = table_from_corners(f"r{r}t{k}", r, corners, ground)
            layout.tables.append(table)
            ids.append(table.id)
            line_points += [(corners[0] + corners[3]) / 2, (corners[1] + corners[2]) / 2]
        layout.rows.append(RowLine(r, np.array(line_points), ids))
        for line, y_line in enumerate(row.pole_lines):
            for k, (x, t) in enumerate(zip(row.pole_x, row.pole_table, strict=True)):
                foot_z = float(row.pole_ground[line][k])
                top = float(scene.panel_z(row, np.array([t]), np.array([x]), np.array([y_line]))[0])
                layout.poles.append(
                    Pole(
                        f"r{r}p{line}-{k}",
                        np.array([x, y_line, foot_z]),
                        top - POLE_TOP_BELOW_PANEL - foot_z,
                        f"r{r}t{t}",
                    )
                )
    return layout


def write_layout_truth(out_dir: Path, scene: Scene) -> None:
    """layout_truth.geojson and terrain_truth.npz beside the bag."""
    origin = tuple(float(v) for v in scene.config.gnss.origin)
    collection = layout_collection(
        scene_layout(scene), Frame.wgs84(origin), {"source": "solarslam simulator (truth)"}
    )
    write_collection(Path(out_dir) / LAYOUT_TRUTH_FILE, collection)
    _write_terrain_truth(Path(out_dir) / TERRAIN_TRUTH_FILE, scene)


def _write_terrain_truth(path: Path, scene: Scene, cell: float = TERRAIN_CELL) -> None:
    """Ground height (ENU up) and vegetation height above it at the centres of `cell` cells over
    the fenced area: value [i, j] at x = x0 + (j + 0.5) cell, y = y0 + (i + 0.5) cell."""
    m = scene.config.park.fence_margin
    x0, y0 = scene.x_min - m, scene.y_min - m
    nx = int(np.ceil((scene.x_max + m - x0) / cell))
    ny = int(np.ceil((scene.y_max + m - y0) / cell))
    gx, gy = np.meshgrid(x0 + cell * (np.arange(nx) + 0.5), y0 + cell * (np.arange(ny) + 0.5))
    xy = np.stack([gx, gy], axis=-1)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f,
            dtm=scene.height(xy).astype(np.float32),
            vegetation_height=scene.calm_canopy(xy).astype(np.float32),
            x0=x0,
            y0=y0,
            cell=cell,
        )
