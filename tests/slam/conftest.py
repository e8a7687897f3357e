from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate
from tests.slam.imu.simulated_drive import Drive, simulated_drive


@pytest.fixture(scope="session")
def drive() -> Drive:
    """A short simulated serpentine and its IMU, for the tests of the IMU's parts."""
    return simulated_drive()


@pytest.fixture(scope="session")
def sim_row(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An 18 s row drive in high vegetation, 512 columns: standstill, the headland with RTK, then
    into the corridor between the panels."""
    config = SimConfig.model_validate(
        {
            "drive": {"seconds": 18.0},
            "vegetation": {"level": "high"},
            "lidar": {"columns": 512},
            "seed": 2,
        }
    )
    out = tmp_path_factory.mktemp("sim_row")
    simulate(config, out)
    return out


def run_slam(args: list[str]) -> dict:
    """`slam run` through the CLI; returns its run.json."""
    result = CliRunner().invoke(app, ["run", *args])
    assert result.exit_code == 0, result.output
    out = Path(args[args.index("--out") + 1])
    return json.loads((out / "run.json").read_text())


@pytest.fixture(scope="session")
def run_no_gnss(sim_row: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run_no_gnss")
    run_slam([str(sim_row / "run.bag"), "--out", str(out), "--no-gnss"])
    return out


@pytest.fixture(scope="session")
def run_gnss(sim_row: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run_gnss")
    run_slam([str(sim_row / "run.bag"), "--out", str(out)])
    return out
