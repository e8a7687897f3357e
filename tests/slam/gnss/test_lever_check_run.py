"""`slam run` with a wrong gnss.lever_arm on a short simulated serpentine with RTK throughout:
one warning line naming the key and the lever arm that fits, and the check in run.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from slam.cli import app
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate

TRUE_LEVER = (-0.25, 0.0, 0.35)


def test_a_wrong_lever_arm_is_one_line_and_in_run_json(tmp_path: Path) -> None:
    config = SimConfig.model_validate(
        {
            "seed": 3,
            "park": {"rows": 3, "row_length": 10.0},
            "lidar": {"columns": 512, "beams": 16},
            "gnss": {"model": "open", "time_to_fix": 0.0, "lever_arm": TRUE_LEVER},
            "drive": {  # down a corridor and through the U-turn into the next
                "scenario": "serpentine",
                "corridor": 0,
                "start_x": -2.0,
                "speed": 1.5,
                "turn_speed": 1.0,
                "standstill": 0.5,
                "seconds": 18.0,
            },
        }
    )
    sim = tmp_path / "sim"
    simulate(config, sim, workers=2)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("gnss:\n  lever_arm: [0.15, 0.0, 0.35]\n")  # 0.4 m off along x
    out = tmp_path / "run"
    args = ["run", str(sim / "run.bag"), "--out", str(out), "--config", str(wrong)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    output = " ".join(result.output.split())  # the console wraps long lines
    assert output.count("gnss.lever_arm") == 2  # the key, then the fix: one line
    report = json.loads((out / "run.json").read_text())
    check = report["setup_checks"]["gnss_lever_arm"]
    assert check["configured"] == [0.15, 0.0, 0.35]
    assert check["verdict"] == "does not fit"
    assert check["identifiable"] == ["x", "y"]
    assert np.allclose(check["fitted"][:2], TRUE_LEVER[:2], atol=0.05)
    [line] = [w for w in report["warnings"] if "gnss.lever_arm" in w]
    assert line.startswith("gnss.lever_arm [0.15, 0, 0.35] does not fit the fixes: they fit [")
    assert line in output
