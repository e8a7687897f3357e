from __future__ import annotations

import json
from pathlib import Path

import laspy
import numpy as np
from typer.testing import CliRunner

from slam.cli import app
from slam.export import classes as cls
from slam.outputs.ply import read_map_ply_chunks


def test_slam_run_with_output_export_writes_export_folder(tmp_path: Path) -> None:
    runner = CliRunner()
    sim = tmp_path / "sim"
    args = ["simulate", str(sim), "--seconds", "3", "--columns", "512", "--workers", "1"]
    assert runner.invoke(app, args).exit_code == 0
    config = tmp_path / "export.yaml"
    config.write_text("output:\n  export: true\n  plots: false\n")
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(sim / "run.bag"), "--out", str(out), "-c", str(config)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "export" / "export.json").read_text())
    georeferenced = json.loads((out / "map.json").read_text())["origin"] is not None
    assert summary["georeferenced"] == georeferenced
    assert summary["crs"] is None or summary["crs"].startswith("WGS 84 / UTM zone")
    las = laspy.read(out / "export" / "map.laz")
    assert cls.GROUND in np.unique(las.classification)
    # GPS time from the stamps map.ply carries: within the drive's 3 s
    (_, _, stamps), *_ = read_map_ply_chunks(out / "map.ply", 10**9)
    assert stamps is not None and np.ptp(stamps) <= 3.5
    assert np.ptp(las.gps_time) <= 3.5
    assert json.loads((out / "run.json").read_text())["seconds"]["write_export"] > 0
