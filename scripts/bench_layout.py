"""The as-built layout against the simulator's truth: a serpentine over three corridors in high
vegetation with GNSS only at the row ends, mapped by `slam run`, its map classified, the tables,
poles and rows fitted, and each scored against the issue's goals.

`slam export` classifies the map, fits the layout (layout.geojson) and writes the rasters and
map.laz that the last rows score.

    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout            # ~40 minutes
    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout_60 --seconds 60   # a look
    .venv/bin/python scripts/bench_layout.py --out /tmp/bench_layout_hill --terrain hillside
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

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
from scripts.bench_run import ROOT, SLAM, sh  # noqa: E402
from slam.layout.geojson import read_layout  # noqa: E402
from slam.layout.georeference import Frame  # noqa: E402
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


def export(run_dir: Path, out: Path) -> None:
    if not (out / "export.json").exists():
        sh([*SLAM, "export", str(run_dir), "--out", str(out)])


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
    export(run_dir, export_dir)
    layout, _ = read_layout(export_dir / "layout.geojson")
    truth, _ = read_layout(sim / "layout_truth.geojson")
    seen_poles = poles_in_view(truth.poles, points)
    seen_tables = tables_in_view(truth.tables, points)
    p = score_poles(truth.poles, layout.poles, seen_poles)
    t = score_tables(truth.tables, layout.tables, seen_tables)
    print(
        f"{meta['duration_s']:.0f} s, {args.terrain}: map {len(points)} points; slam export "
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
    raster_rows(export_dir, sim, origin, truth, seen_poles)


def raster_rows(export_dir: Path, sim: Path, origin, truth, seen_poles) -> None:
    """The rasters' and the LAZ's rows."""
    names = (
        ("vegetation height RMSE (m)", "vegetation_height.tif"),
        ("DTM RMSE (m)", "dtm.tif"),
        ("LAZ pole foot in UTM (m)", "map.laz"),
    )
    terrain = TerrainTruth.read(sim / "terrain_truth.npz")
    frame = Frame.wgs84(origin)
    for name, file in names:
        path = export_dir / file
        if file == "map.laz":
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
