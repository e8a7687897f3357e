"""`slam evaluate RUN`: errors in the run's own ENU frame (map.json), outages as the run had them
(the fixes it used, run.json and gnss_used.csv). The run folders are written by hand: a 20 s drive
east at 1 m/s whose GNSS starts in RTK float, so the first RTK-fixed fix is 3 m down the row."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from evaluation.evaluate import EvaluationOptions
from evaluation.evaluate import evaluate as evaluate_run
from evaluation.run_folder import RunGnss
from slam.cli import app
from slam.config import SlamConfig
from slam.geometry.trajectory import Trajectory
from slam.gnss.fixes import GnssMeasurement
from slam.io.trajectory_files import write_tum
from slam.outputs.gnss_used import GNSS_USED, write_gnss_used
from slam.outputs.map_json import write_map_json
from slam.study.cells import BagInput
from slam.study.tasks import _evaluate as study_evaluate
from tests.bagmaker import RawBag, fix_msg

ORIGIN = (48.30, 11.60, 480.0)  # the first fix: where the mapper puts its ENU origin
FLOAT_UNTIL = 3.0  # s of RTK float at the start
T0 = 100.0


def enu(t: np.ndarray) -> np.ndarray:
    return np.c_[t - T0, np.zeros_like(t), np.zeros_like(t)]


def fix_bag(path: Path, delay: float = 0.0) -> Path:
    """Fixes at 5 Hz: RTK float (0.2 m) for the first 3 s, RTK fixed (1 cm) after; recorded
    `delay` s after their header stamps."""
    with RawBag(path, "ros1") as writer:
        for t in T0 + np.arange(0.0, 20.0, 0.2):
            lat, lon, alt = pymap3d.enu2geodetic(*enu(np.array([t]))[0], *ORIGIN)
            var = 0.04 if t < T0 + FLOAT_UNTIL else 1e-4
            msg = fix_msg(writer.ts, t, lat, lon, alt, 2, var)
            writer.write("/fix", "sensor_msgs/msg/NavSatFix", msg, t + delay)
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fix_bag(tmp_path_factory.mktemp("bag") / "run.bag")


def run_folder(root: Path, bag: Path, used: np.ndarray, dropout: list[str]) -> Path:
    """What `slam run` leaves: the true trajectory in ENU at ORIGIN, map.json, run.json and the
    fixes it used."""
    out = root / "run"
    out.mkdir()
    t = T0 + np.arange(0.0, 20.0 + 1e-9, 0.1)
    write_tum(Trajectory(t, enu(t), Rotation.identity(len(t))), out / "trajectory_tum.txt")
    points = np.zeros((1, 3))
    write_map_json(out / "map.json", frame="enu", origin=ORIGIN, voxel_size=0.1, points=points)
    write_gnss_used(
        out / GNSS_USED,
        [GnssMeasurement(float(s), enu(np.array([s]))[0], np.eye(3), 0, 0.0) for s in used],
    )
    report = {
        "input": {"paths": [str(bag)]},
        "frame": "enu",
        "gnss": {"enabled": True, "dropout": dropout, "used": len(used), "used_file": GNSS_USED},
    }
    (out / "run.json").write_text(json.dumps(report))
    return out


def evaluate(args: list[str]) -> tuple[str, dict, str]:
    out = Path(args[args.index("--out") + 1])
    result = CliRunner().invoke(app, ["evaluate", *args, "--align", "none", "--no-plots"])
    assert result.exit_code == 0, result.output
    return (
        result.output,
        json.loads((out / "metrics.json").read_text()),
        (out / "report.md").read_text(),
    )


def test_the_run_origin_is_the_evaluation_origin(bag: Path, tmp_path: Path) -> None:
    """The first RTK-fixed fix is 3 m down the row: measured from there, the 3 m driven in RTK
    float would be error."""
    run = run_folder(tmp_path, bag, T0 + np.arange(0.0, 20.0, 0.2), [])
    for estimate in (run, run / "trajectory_tum.txt"):
        out = tmp_path / f"eval_{estimate.name}"
        output, metrics, _ = evaluate([str(estimate), "--reference", str(bag), "--out", str(out)])
        assert metrics["global_error"]["max"] < 0.01, output
        assert "map.json" in output and metrics["notes"] == []


def test_a_forced_origin_that_is_not_the_runs_is_said(bag: Path, tmp_path: Path) -> None:
    run = run_folder(tmp_path, bag, T0 + np.arange(0.0, 20.0, 0.2), [])
    other = pymap3d.enu2geodetic(3.0, 0.0, 0.0, *ORIGIN)
    out = tmp_path / "eval"
    output, metrics, report = evaluate(
        [
            str(run),
            "--reference",
            str(bag),
            "--origin",
            ",".join(map(str, other)),
            "--out",
            str(out),
        ]
    )
    assert metrics["global_error"]["mean"] == pytest.approx(3.0, abs=0.01)
    (note,) = metrics["notes"]
    assert "3.000 m from the run's own ENU origin" in note and note in report
    assert "note:" in output and "3.000 m from the run's own" in output


def test_outages_are_those_of_the_run(bag: Path, tmp_path: Path) -> None:
    """The run used GNSS only for its first and last 5 s (dropout time:5-15): one outage of 10 s,
    whatever the reference, and the error binned by the time since the run's last fix."""
    stamps = T0 + np.arange(0.0, 20.0, 0.2)
    used = stamps[(stamps < T0 + 5.0) | (stamps >= T0 + 15.0)]
    run = run_folder(tmp_path, bag, used, ["time:5-15"])
    truth = tmp_path / "reference_tum.txt"
    t = T0 + np.arange(0.0, 20.0 + 1e-9, 0.05)
    write_tum(Trajectory(t, enu(t), Rotation.identity(len(t))), truth)
    for reference in (truth, bag):
        out = tmp_path / f"eval_{reference.name}"
        _, metrics, report = evaluate([str(run), "--reference", str(reference), "--out", str(out)])
        segments = metrics["segments"]
        assert segments["outages"] == 1, reference
        assert segments["longest_outage_s"] == pytest.approx(10.0 - 1.0, abs=0.3)
        assert segments["since_loss"]["count"][1] > 0  # 5-10 s after the last fix
        assert "the 50 fixes the run used, dropout time:5-15" in report


def test_the_time_offset_moves_the_estimate_not_the_runs_fixes() -> None:
    """The LiDAR clock runs 2 s behind the GNSS: the offset brings the estimate onto the
    reference's clock, while the fixes the run used are GNSS stamps on that clock already, so the
    outage (dropout time:5-15) still starts 5 s in, not 7 s."""
    t = T0 + np.arange(0.0, 20.0 + 1e-9, 0.1)
    truth = Trajectory(t, enu(t), Rotation.identity(len(t)))
    lidar = Trajectory(t - 2.0, enu(t), Rotation.identity(len(t)))
    stamps = T0 + np.arange(0.0, 20.0, 0.2)
    used = RunGnss(stamps[(stamps < T0 + 5.0) | (stamps >= T0 + 15.0)], ["time:5-15"])
    result = evaluate_run(
        lidar, truth, EvaluationOptions(align="none", time_offset=2.0), run_gnss=used
    )
    since = dict(
        zip(np.round(result.matched.ref.stamps - T0, 1), result.since_good_fix, strict=True)
    )
    assert since[0.0] == 0.0 and since[15.0] == 0.0
    assert since[6.0] == pytest.approx(6.0 - 4.8)  # 1.2 s after the last fix, at 4.8 s
    assert result.global_error.horizontal.max() < 1e-6


def test_a_study_cell_has_the_outages_of_its_run(bag: Path, tmp_path: Path) -> None:
    """A study cell's metrics.json and `slam evaluate cells/ID` agree: a periodic dropout
    (GNSS 0-10 s, none 10-20 s) is an outage of the cell, though no time window says so."""
    stamps = T0 + np.arange(0.0, 20.0, 0.2)
    run = run_folder(tmp_path, bag, stamps[stamps < T0 + 10.0], ["periodic:20/10"])
    result = SimpleNamespace(origin=ORIGIN, stamps=stamps, frame="enu")
    cell_bag = BagInput("run", (bag,), (), None, False, "")
    evaluation = study_evaluate(run, result, cell_bag, SlamConfig(), "auto")  # type: ignore[arg-type]
    segments = evaluation.summary()["segments"]
    assert segments["good_fixes"] == "the 50 fixes the run used, dropout periodic:20/10"
    assert segments["longest_outage_s"] == pytest.approx(10.0 - 1.0, abs=0.3)
    _, metrics, _ = evaluate([str(run), "--reference", str(bag), "--out", str(tmp_path / "eval")])
    assert metrics["segments"] == segments


def test_the_bag_is_read_with_the_runs_stamps_and_gate(tmp_path: Path) -> None:
    """A run made with input.stamp_source: record, of a bag recorded 1 s after its header stamps,
    has its trajectory and fixes on the record clock: read by its header stamps, the bag's GNSS
    would be 1 s (1 m) off. A run's gnss.max_speed of 0.1 m/s without slack finds every fix of
    the 1 m/s drive unreachable, unless --max-speed says otherwise."""
    bag = fix_bag(tmp_path / "late.bag", delay=1.0)
    stamps = T0 + np.arange(0.0, 20.0, 0.2)
    run = run_folder(tmp_path, bag, stamps + 1.0, [])
    t = T0 + np.arange(0.0, 20.0 + 1e-9, 0.1)
    write_tum(Trajectory(t + 1.0, enu(t), Rotation.identity(len(t))), run / "trajectory_tum.txt")
    (run / "config.yaml").write_text("input: {stamp_source: record}\n")
    _, metrics, _ = evaluate([str(run), "--reference", str(bag), "--out", str(tmp_path / "a")])
    assert metrics["global_error"]["max"] < 0.01
    config = "input: {stamp_source: record}\ngnss: {max_speed: 0.1, advanced: {speed_sigmas: 0}}\n"
    (run / "config.yaml").write_text(config)
    args = [str(run), "--reference", str(bag), "--align", "none", "--no-plots"]
    refused = CliRunner().invoke(app, ["evaluate", *args, "--out", str(tmp_path / "b")])
    assert refused.exit_code != 0 and "unreachable" in refused.output
    out = ["--max-speed", "40", "--out", str(tmp_path / "c")]
    _, metrics, _ = evaluate([str(run), "--reference", str(bag), *out])
    assert metrics["global_error"]["max"] < 0.01


def test_a_run_written_in_the_old_config_layout_is_read_without_warnings(
    bag: Path, tmp_path: Path
) -> None:
    """Its config.yaml names tuning knobs at their sections' top level: read as the run read it,
    with no warning about keys the user never wrote."""
    run = run_folder(tmp_path, bag, T0 + np.arange(0.0, 20.0, 0.2), [])
    (run / "config.yaml").write_text("input:\n  sweep_period: 0.1\ngnss:\n  speed_sigmas: 2.0\n")
    out = tmp_path / "eval"
    output, metrics, _ = evaluate([str(run), "--reference", str(bag), "--out", str(out)])
    assert "warning" not in output and metrics["global_error"]["max"] < 0.01
