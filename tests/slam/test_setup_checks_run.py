"""`slam run` with a wrong input.imu_rotation on a simulated drive: one warning line naming the key
and the rotation that fits, and the checks' verdicts in run.json."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from slam.cli import app


def test_a_wrong_imu_rotation_is_one_line_and_in_run_json(sim_row: Path, tmp_path: Path) -> None:
    config = tmp_path / "wrong.yaml"
    # the simulated IMU has the LiDAR's axes; this config turns it 90 degrees about x
    config.write_text("input:\n  imu_rotation: [0.7071068, 0, 0, 0.7071068]\n  max_scans: 100\n")
    out = tmp_path / "run"
    args = ["run", str(sim_row / "run.bag"), "--out", str(out), "--config", str(config)]
    result = CliRunner().invoke(app, [*args, "--no-gnss"])
    assert result.exit_code == 0, result.output
    expected = (
        "input.imu_rotation [0.7071, 0, 0, 0.7071] does not fit: the gyro fits [0, 0, 0, 1] "
        "(90° about -x); set input.imu_rotation: [0, 0, 0, 1]"
    )
    output = " ".join(result.output.split())  # the console wraps long lines
    assert output.count("input.imu_rotation") == 2  # the key, then the fix: one line
    assert expected in output
    report = json.loads((out / "run.json").read_text())
    assert expected in report["warnings"]
    checks = report["setup_checks"]["imu_rotation"]
    assert checks["configured"] == [0.7071, 0.0, 0.0, 0.7071]
    assert checks["gyro"]["verdict"] == "does not fit"
    assert checks["gyro"]["fitting"] == [0.0, 0.0, 0.0, 1.0]
    assert checks["gravity"]["verdict"] == "does not fit"
    assert abs(checks["gravity"]["tilt_degrees"] - 90) < 5


def test_the_right_rotation_passes_quietly(run_no_gnss: Path) -> None:
    report = json.loads((run_no_gnss / "run.json").read_text())
    checks = report["setup_checks"]
    assert checks["imu_rotation"]["gyro"]["verdict"] in ("fits", "not enough excitation")
    assert checks["imu_rotation"]["gravity"]["verdict"] == "fits"
    assert not [w for w in report["warnings"] if "imu_rotation" in w]
