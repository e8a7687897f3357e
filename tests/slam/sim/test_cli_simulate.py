from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.io import Scan, open_source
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
        "layout_truth.geojson",
        "terrain_truth.npz",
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


def test_field_flags_reach_the_simulation(tmp_path: Path) -> None:
    """The motion and sensor flags land in meta.json's config; at 20 Hz the scans are 0.05 s
    apart and each sweep's point times stay within its 0.05 s."""
    out = tmp_path / "field"
    flags = ["--terrain", "hillside", "--rough", "0.01", "--turn", "spot", "--corridors", "3"]
    flags += ["--speed", "1.5", "--beams", "32", "--rate", "20"]
    result = runner.invoke(
        app,
        ["simulate", str(out), "--scenario", "serpentine", "--seconds", "0.5", "--columns", "512"]
        + ["--workers", "1", *flags],
    )
    assert result.exit_code == 0, result.output
    config = json.loads((out / "meta.json").read_text())["config"]
    assert config["ground"]["terrain"] == "hillside" and config["ground"]["slope_x"] == 0.06
    assert (config["drive"]["vibration"], config["drive"]["turn"]) == (0.01, "spot")
    assert (config["drive"]["corridors"], config["drive"]["speed"]) == (3, 1.5)
    assert (config["lidar"]["beams"], config["lidar"]["rate_hz"]) == (32, 20)
    with open_source([out / "run.bag"]) as source:
        scans = [r for r in source.records() if isinstance(r, Scan)]
    np.testing.assert_allclose(np.diff([s.stamp for s in scans]), 0.05, atol=1e-6)
    assert len(scans) == 10 and all(s.time.max() < 0.05 and s.ring.max() == 31 for s in scans)
    labels = np.load(out / "labels.npz")
    assert labels["labels"].shape == (10, 32 * 512)
    np.testing.assert_allclose(labels["stamps"], [s.stamp for s in scans], atol=1e-6)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--beams", "48"], "'48' is not one of '32', '64', '128'"),
        (["--rate", "15"], "'15' is not one of '10', '20'"),
        (["--terrain", "alpine"], "'alpine' is not one of 'flat', 'hillside'"),
        (["--turn", "kturn"], "'kturn' is not one of 'uturn', 'spot'"),
        (["--rough", "0.05"], "0.05 is not in the range 0.0<=x<=0.02"),
        (["--speed", "2.5"], "2.5 is not in the range 0.1<=x<=2.0"),
        (["--scenario", "serpentine", "--corridors", "5"], "needs drive.corridors"),
    ],
)
def test_bad_field_flags_are_one_line(tmp_path: Path, flags: list[str], message: str) -> None:
    result = runner.invoke(app, ["simulate", str(tmp_path / "o"), *flags])
    assert result.exit_code == 2 and message in result.output
    assert not (tmp_path / "o").exists()


def test_help_has_examples() -> None:
    result = runner.invoke(app, ["simulate", "--help"])
    assert result.exit_code == 0 and "slam simulate sim/" in result.output


@pytest.mark.parametrize("path", sorted(PRESETS.glob("*.yaml")), ids=lambda p: p.name)
def test_presets_validate(path: Path) -> None:
    config = sim_config(path, {"drive.seconds": 1.0})
    assert config.drive.seconds == 1.0
