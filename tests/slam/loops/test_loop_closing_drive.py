"""End to end on a small simulated serpentine: down one corridor, back along the next (the same
rows seen from the other side), and past the start again. Without GNSS the mapper must find
loop closures, none of them false, and draw them on the map."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from evaluation.evaluate import EvaluationOptions, evaluate
from slam.cli import app
from slam.io.trajectory_files import read_trajectory
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate

CLOSE = 0.2  # m: every closure this close to the true relative pose (a row is 4.5 m away)


@pytest.fixture(scope="module")
def serpentine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = SimConfig.model_validate(
        {
            "seed": 4,
            "park": {"rows": 4, "row_length": 24.0},
            "vegetation": {"level": "low"},
            "lidar": {"columns": 512, "beams": 32},  # half the rays: the suite stays short
            "drive": {
                "scenario": "serpentine",
                "corridors": 2,
                "corridor": 1,
                "speed": 1.5,
                "turn_speed": 1.0,
                "standstill": 1.0,
            },
        }
    )
    out = tmp_path_factory.mktemp("serpentine")
    simulate(config, out, workers=2)
    return out


@pytest.fixture(scope="module")
def mapped(serpentine: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("serpentine_run")
    result = CliRunner().invoke(
        app, ["run", str(serpentine / "run.bag"), "--out", str(out), "--no-gnss"]
    )
    assert result.exit_code == 0, result.output
    (out / "console.txt").write_text(result.output)
    return out


def _pose(reference, stamp: float) -> np.ndarray:
    k = int(np.argmin(np.abs(reference.stamps - stamp)))
    pose = np.eye(4)
    pose[:3, :3] = reference.orientations[k].as_matrix()
    pose[:3, 3] = reference.positions[k]
    return pose


def test_closures_are_found_and_none_is_false(mapped: Path, serpentine: Path) -> None:
    report = json.loads((mapped / "run.json").read_text())
    loops = report["loops"]
    assert loops["accepted"] >= 2
    stamps = read_trajectory(mapped / "trajectory_tum.txt").stamps
    reference = read_trajectory(serpentine / "reference_tum.txt")
    for closure in loops["closures"]:
        truth = np.linalg.inv(_pose(reference, stamps[closure["i"]])) @ _pose(
            reference, stamps[closure["j"]]
        )
        x, y, z, *quat = closure["relative_tum"]
        assert np.linalg.norm(truth[:3, 3] - [x, y, z]) < CLOSE
        angle = Rotation.from_matrix(truth[:3, :3]).inv() * Rotation.from_quat(quat)
        assert np.degrees(angle.magnitude()) < 1.0
    assert sum(loops["rejected_by_reason"].values()) == loops["rejected"]
    gravity = report["gravity"]["factors"]  # each with its bias' prior or walk
    assert report["graph"]["factors"] == report["graph"]["nodes"] + loops["accepted"] + 2 * gravity


def test_the_loop_keeps_the_map_in_place(mapped: Path, serpentine: Path) -> None:
    est = read_trajectory(mapped / "trajectory_tum.txt")
    ref = read_trajectory(serpentine / "reference_tum.txt")
    summary = evaluate(est, ref, EvaluationOptions(align="start")).summary()
    assert summary["global_error"]["mean"] < 0.15
    assert summary["global_error"]["final"] < 0.15


def test_the_loop_search_has_its_own_progress_bar(mapped: Path) -> None:
    """Verifying candidates takes seconds to minutes after the scans are done: its own bar."""
    report = json.loads((mapped / "run.json").read_text())
    console = (mapped / "console.txt").read_text()
    assert "mapping" in console
    assert "loop closures" in console
    n = report["loops"]["candidates"]
    assert re.search(rf"loop closures .* {n}/{n}\s+candidates", console)
    nodes = report["counts"]["nodes"]
    assert re.search(rf"mapping .* {nodes}/{nodes}\s+scans", console)
