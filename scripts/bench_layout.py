"""The as-built layout against the simulator's truth: a serpentine over three corridors in high
vegetation with GNSS only at the row ends, mapped by `slam run`, its map classified, the tables,
poles and rows fitted, and each scored against the issue's goals.

The map is classified with `slam export`'s classes (map.laz) where that command exists; without
it, with the panel_pole segmentation run on the map in tiles over a ground from the map's lowest
points (`classify_map`, here). The raster and LAZ rows need `slam export`'s files.

    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout            # ~40 minutes
    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout_60 --seconds 60   # a look
    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout_hill --terrain hillside
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.interpolate import RegularGridInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.layout import (  # noqa: E402
    TerrainTruth,
    poles_in_view,
    score_laz_pole_feet,
    score_poles,
    score_raster,
    score_tables,
    tables_in_view,
)
from frontends.builtin.panel_pole import PanelPoleConfig, panels_and_poles  # noqa: E402
from scripts.bench_run import ROOT, SLAM, sh  # noqa: E402
from slam.layout.build import build_layout  # noqa: E402
from slam.layout.geojson import read_layout  # noqa: E402
from slam.layout.georeference import Frame  # noqa: E402
from slam.layout.output import write_layout  # noqa: E402
from slam.layout.table_fit import TableFitOptions  # noqa: E402
from slam.outputs.ply import read_map_ply  # noqa: E402

PRESET = ROOT / "configs" / "simulator" / "serpentine_high.yaml"
GOALS = {  # name: (goal, at least (True) or at most)
    "poles found": (0.99, True),
    "false poles": (0, False),
    "pole position RMS (m)": (0.05, False),
    "pole height, largest error (m)": (0.05, False),
    "tables found": (0.99, True),
    "false tables": (0, False),
    "table corner RMS (m)": (0.10, False),
    "table tilt, largest error (deg)": (1.0, False),
    "table azimuth, largest error (deg)": (0.2, False),
    "vegetation height RMSE (m)": (0.08, False),
    "DTM RMSE (m)": (0.05, False),
    "LAZ pole foot in UTM (m)": (0.03, False),
}
GroundHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


def simulate(folder: Path, args: argparse.Namespace) -> None:
    if (folder / "meta.json").exists():
        return
    flags = ["--corridors", "3", "--terrain", args.terrain]
    flags += ["--seconds", str(args.seconds)] if args.seconds else []
    flags += ["--seed", str(args.seed)] if args.seed is not None else []
    sh([*SLAM, "simulate", str(folder), "--config", str(PRESET), *flags])


def run(sim: Path, out: Path) -> None:
    if not (out / "run.json").exists():
        region = f"region:{sim / 'rows.geojson'}"
        sh([*SLAM, "run", str(sim / "run.bag"), "--out", str(out), "--gnss-dropout", region])


def export(run_dir: Path, out: Path) -> bool:
    """`slam export`'s files, where the command exists."""
    has = subprocess.run([*SLAM, "export", "--help"], cwd=ROOT, capture_output=True).returncode
    if has != 0:
        return False
    if not (out / "map.laz").exists():
        sh([*SLAM, "export", str(run_dir), "--out", str(out)])
    return True


def lowest_ground(points: np.ndarray, cell: float = 0.5) -> GroundHeight:
    """The ground as the map's lowest point per `cell`, low strays taken out (a 3 x 3 median),
    empty cells filled from the nearest, interpolated bilinearly."""
    lo = points[:, :2].min(axis=0)
    ij = np.floor((points[:, :2] - lo) / cell).astype(np.int64)
    grid = np.full(ij.max(axis=0) + 1, np.inf)
    np.minimum.at(grid, (ij[:, 0], ij[:, 1]), points[:, 2])
    empty = ~np.isfinite(grid)
    nearest = ndimage.distance_transform_edt(empty, return_distances=False, return_indices=True)
    grid = ndimage.median_filter(grid[tuple(nearest)], size=3)
    axes = [lo[k] + cell * (np.arange(grid.shape[k]) + 0.5) for k in (0, 1)]
    surface = RegularGridInterpolator(axes, grid, bounds_error=False, fill_value=None)
    return lambda x, y: surface(np.c_[np.ravel(x), np.ravel(y)]).reshape(np.shape(x))


def classify_map(
    points: np.ndarray, z_ground: GroundHeight, tile: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    """Panel and pole masks of the map's points: panel_pole's segmentation on each tile, its
    points seen from a point 1 m above the tile's middle (the segmentation's sensor), heights
    above `z_ground`; poles are what it keeps off the panel planes."""
    config = PanelPoleConfig(reference="local")
    keep = np.zeros(len(points), bool)
    height = points[:, 2] - z_ground(points[:, 0], points[:, 1])
    key = np.floor(points[:, :2] / tile).astype(np.int64)
    _, tile_of = np.unique(key[:, 0] * 1_000_003 + key[:, 1], return_inverse=True)
    for k in range(int(tile_of.max()) + 1):
        idx = np.flatnonzero(tile_of == k)
        middle = (key[idx[0]] + 0.5) * tile
        centre = np.r_[middle, float(z_ground(middle[:1], middle[1:])[0]) + 1.0]
        keep[idx] = panels_and_poles(points[idx] - centre, height[idx], config)
    panel = keep & (height > config.min_panel_height)
    # the panel planes' points: those kept with a plane of neighbours (poles are plumb lines)
    return panel & _planar(points, panel), keep & ~(panel & _planar(points, panel))


def _planar(points: np.ndarray, mask: np.ndarray, cell: float = 0.3) -> np.ndarray:
    """Points whose level `cell` holds at least 3 kept points spread over 10 cm (a panel's
    patch), not a pole's single column."""
    ij = np.floor(points[:, :2] / cell).astype(np.int64)
    keys = ij[:, 0] * 1_000_003 + ij[:, 1]
    _, where, counts = np.unique(keys[mask], return_inverse=True, return_counts=True)
    spread = np.zeros(counts.size)
    xy = points[mask, :2]
    for k in range(2):
        lo = np.full(counts.size, np.inf)
        hi = np.full(counts.size, -np.inf)
        np.minimum.at(lo, where, xy[:, k])
        np.maximum.at(hi, where, xy[:, k])
        spread = np.maximum(spread, hi - lo)
    out = np.zeros(len(points), bool)
    out[np.flatnonzero(mask)] = (counts[where] >= 3) & (spread[where] >= 0.1)
    return out


def verdict(name: str, value: float | None, note: str = "") -> str:
    goal, at_least = GOALS[name]
    bound = f"{'>=' if at_least else '<='} {goal:g}"
    if value is None or not np.isfinite(value):
        return f"{name:38s} {'-':>9s}  {bound:>8s}  not measured{': ' + note if note else ''}"
    ok = value >= goal if at_least else value <= goal
    shown = f"{value:.1%}" if "found" in name else f"{value:.3f}"
    return f"{name:38s} {shown:>9s}  {bound:>8s}  {'ok' if ok else 'NO'}  {note}"


def main() -> None:
    args = parse_args()
    out: Path = args.out
    sim, run_dir, export_dir = out / "sim", out / "run", out / "export"
    simulate(sim, args)
    run(sim, run_dir)
    meta = json.loads((sim / "meta.json").read_text())
    origin = (meta["origin"]["lat"], meta["origin"]["lon"], meta["origin"]["alt"])
    points, _ = read_map_ply(run_dir / "map.ply")
    exported = export(run_dir, export_dir)
    z_ground = lowest_ground(points)
    panel, pole = classify_map(points, z_ground)
    # the design's table length, as the park's operator knows it: splits tables that touch
    design = TableFitOptions(table_length=meta["config"]["park"]["table_length"])
    layout = build_layout(points, panel, pole, z_ground, design)
    write_layout(out / "layout", layout, origin, points=points)
    truth, _ = read_layout(sim / "layout_truth.geojson")
    seen_poles = poles_in_view(truth.poles, points)
    seen_tables = tables_in_view(truth.tables, points)
    p = score_poles(truth.poles, layout.poles, seen_poles)
    t = score_tables(truth.tables, layout.tables, seen_tables)
    print(
        f"{meta['duration_s']:.0f} s, {args.terrain}: map {len(points)} points, "
        f"{panel.sum()} panel, {pole.sum()} pole (classified by "
        f"{'slam export' if exported else 'panel_pole on the map in tiles: no slam export'}); "
        f"fitted {len(layout.tables)} tables, {len(layout.poles)} poles, {len(layout.rows)} rows"
    )
    print(f"{'goal':38s} {'value':>9s}  {'target':>8s}")
    print(verdict("poles found", p["found"], f"of {p['in_view']} in view"))
    print(verdict("false poles", p["false"]))
    print(verdict("pole position RMS (m)", p["position_rms"]))
    print(
        verdict(
            "pole height, largest error (m)", p["height_max_error"], f"RMS {p['height_rms']:.3f}"
        )
    )  # noqa: E501
    print(verdict("tables found", t["found"], f"of {t['in_view']} in view"))
    print(verdict("false tables", t["false"]))
    print(verdict("table corner RMS (m)", t["corner_rms"]))
    print(verdict("table tilt, largest error (deg)", t["tilt_max_error"]))
    print(verdict("table azimuth, largest error (deg)", t["azimuth_max_error"]))
    raster_rows(export_dir if exported else None, sim, origin, truth, seen_poles)


def raster_rows(export_dir: Path | None, sim: Path, origin, truth, seen_poles) -> None:
    """The rasters' and the LAZ's rows: scored where slam export wrote them."""
    names = (
        ("vegetation height RMSE (m)", "vegetation_height.tif"),
        ("DTM RMSE (m)", "dtm.tif"),
        ("LAZ pole foot in UTM (m)", "map.laz"),
    )
    terrain = TerrainTruth.read(sim / "terrain_truth.npz")
    frame = Frame.wgs84(origin)
    for name, file in names:
        path = None if export_dir is None else export_dir / file
        if path is None or not path.exists():
            print(verdict(name, None, "no slam export" if export_dir is None else f"no {file}"))
        elif file == "map.laz":
            s = score_laz_pole_feet(path, truth.poles, seen_poles, frame)
            print(verdict(name, s["rms"], f"RMS over {s['poles']} poles, largest {s['max']:.3f}"))
        else:
            quantity = "dtm" if file == "dtm.tif" else "vegetation_height"
            mask = terrain.vegetation_height > 0.05 if quantity != "dtm" else None
            s = score_raster(path, terrain, quantity, frame, mask)
            print(verdict(name, s["rmse"], f"over {s['cells']} cells ({s['coverage']:.0%})"))


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_layout"))
    parser.add_argument("--seconds", type=float, default=None, help="a shorter drive")
    parser.add_argument("--terrain", choices=["flat", "hillside"], default="flat")
    parser.add_argument("--seed", type=int, default=None, help="simulate with this seed")
    return parser.parse_args()


if __name__ == "__main__":
    main()
