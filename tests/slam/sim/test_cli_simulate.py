from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.sim.config import sim_config

runner = CliRunner()
PRESETS = Path(__file__).resolve().parents[3] / "configs" / "simulator"


def test_simulate_writes_everything_and_prints_stats(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    result = runner.invoke(
        app,
        [
            "simulate",
            str(out),
            "--seconds",
            "0.5",
            "--columns",
            "512",
            "--vegetation",
            "high",
            "--workers",
            "1",
            "--stats",
            "--format",
            "ros2-mcap",
        ],
    )
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == {
        "run",
        "reference_tum.txt",
        "labels.npz",
        "gnss_truth.csv",
        "meta.json",
        "rows.geojson",
        "topdown.png",
        ".solarslam.json",  # the mark of a `slam simulate` result
    }
    assert "vegetation" in result.output and "returns by class and range" in result.output
    meta = json.loads((out / "meta.json").read_text())
    assert meta["format"] == "ros2-mcap" and meta["counts"]["scans"] == 5
    info = runner.invoke(app, ["info", str(out / "run"), "--json"])
    assert json.loads(info.output)["format"] == "ros2-mcap"


def test_bad_simulator_input_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulator:\n  park: {rows: 1, tilt: 30}\n")
    result = runner.invoke(app, ["simulate", str(tmp_path / "o"), "--config", str(bad)])
    assert result.exit_code == 2 and "park.tilt: unknown key" in result.output
    result = runner.invoke(app, ["simulate", str(tmp_path / "o"), "--format", "bag2"])
    assert result.exit_code == 2 and "--format bag2" in result.output
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_help_has_examples() -> None:
    result = runner.invoke(app, ["simulate", "--help"])
    assert result.exit_code == 0 and "slam simulate sim/" in result.output


@pytest.mark.parametrize("path", sorted(PRESETS.glob("*.yaml")), ids=lambda p: p.name)
def test_presets_validate(path: Path) -> None:
    config = sim_config(path, {"drive.seconds": 1.0})
    assert config.drive.seconds == 1.0
