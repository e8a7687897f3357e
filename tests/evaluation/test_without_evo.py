"""`slam evaluate` without evo (an optional extra): every metric but APE and RPE, and a note."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from evaluation.evaluate import EVO_MISSING
from slam.cli import app
from slam.geometry.trajectory import Trajectory
from slam.io.trajectory_files import write_tum

runner = CliRunner()


def hide_evo(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make `import evo` fail as it does where evo is not installed (undone after the test)."""
    for name in list(sys.modules):
        if name == "evaluation.evo_metrics" or name.split(".")[0] == "evo":
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "evo", None)


def evaluate_files(tmp_path: Path, out: str) -> dict:
    t = 10.0 + np.arange(0.0, 30.0, 0.1)
    positions = np.c_[t - 10.0, np.sin(0.3 * t), 0.05 * np.cos(t)]
    ref = Trajectory(
        t, positions, Rotation.from_euler("z", 0.3 * np.cos(0.3 * t)[:, None]), name="ref"
    )
    est = ref.transformed(Rotation.from_euler("z", 0.01), np.array([0.2, -0.1, 0.0]))
    est.name = "est"
    write_tum(ref, tmp_path / "ref.txt")
    write_tum(est, tmp_path / "est.txt")
    args = ["evaluate", str(tmp_path / "est.txt"), "--reference", str(tmp_path / "ref.txt")]
    result = runner.invoke(
        app, [*args, "--align", "se3", "--no-plots", "--out", str(tmp_path / out)]
    )
    assert result.exit_code == 0, result.output
    return json.loads((tmp_path / out / "metrics.json").read_text())


def test_evaluate_without_evo_writes_every_other_metric_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with_evo = evaluate_files(tmp_path, "with")
    hide_evo(monkeypatch)
    with pytest.raises(ModuleNotFoundError):
        import evaluation.evo_metrics  # noqa: F401
    without = evaluate_files(tmp_path, "without")
    assert with_evo["ape"]["rmse"] > 0 and with_evo["rpe"]["rmse"] > 0
    assert without["ape"] is None and without["rpe"] is None
    assert without["notes"] == [*with_evo["notes"], EVO_MISSING]
    drop = ("ape", "rpe", "notes")
    assert {k: v for k, v in without.items() if k not in drop} == {
        k: v for k, v in with_evo.items() if k not in drop
    }
    assert "| est |" in (tmp_path / "without" / "report.md").read_text()
