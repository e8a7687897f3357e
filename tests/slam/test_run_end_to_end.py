"""A short simulator bag through `slam run` and `slam evaluate`: outputs readable by evo and
Open3D, GNSS bookkeeping, pose stamps, and accuracy within bounds derived from the targets."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
import yaml
from evo.tools import file_interface
from typer.testing import CliRunner

from evaluation.association import associate
from evaluation.evaluate import EvaluationOptions, evaluate
from slam.cli import app
from slam.io.output_folder import MARKER
from slam.io.trajectory_files import read_trajectory
from slam.outputs.ply import read_map_ply

from .conftest import run_slam

OUTPUTS = {
    "trajectory_tum.txt",
    "odometry_tum.txt",
    "map.ply",
    "map.json",
    "map_topdown.png",
    "degeneracy.png",
    "graph.g2o",
    "config.yaml",
    "run.json",
}


def errors(run: Path, sim: Path, align: str) -> dict:
    est = read_trajectory(run / "trajectory_tum.txt")
    ref = read_trajectory(sim / "reference_tum.txt")
    return evaluate(est, ref, EvaluationOptions(align=align)).summary()


def test_run_writes_every_output_in_readable_formats(run_no_gnss: Path) -> None:
    assert OUTPUTS <= {p.name for p in run_no_gnss.iterdir()}
    hidden = [p.name for p in run_no_gnss.iterdir() if p.name.startswith(".")]
    assert hidden == [MARKER]  # the mark of a `slam run` result, and no temp left
    traj = file_interface.read_tum_trajectory_file(str(run_no_gnss / "trajectory_tum.txt"))
    report = json.loads((run_no_gnss / "run.json").read_text())
    assert traj.num_poses == report["counts"]["nodes"] == report["graph"]["nodes"]
    cloud = o3d.t.io.read_point_cloud(str(run_no_gnss / "map.ply"))
    points, intensity = read_map_ply(run_no_gnss / "map.ply")
    assert cloud.point.positions.shape[0] == points.shape[0] > 10_000
    assert "intensity" in cloud.point and intensity is not None
    meta = json.loads((run_no_gnss / "map.json").read_text())
    assert meta["frame"] == "odom" and meta["origin"] is None and meta["points"] == len(points)
    config = yaml.safe_load((run_no_gnss / "config.yaml").read_text())
    assert config["gnss"]["enabled"] is False and "odometry" in config
    assert report["seconds"]["odometry"] > 0 and report["real_time_factor"] > 0
    for clock in ("wall", "cpu"):
        pace = report["seconds_per_scan_by_tenth"][clock]
        assert len(pace) == 10 and min(pace) > 0
    peaks = report["peak_memory_mb"]  # the process's peak so far at the end of each stage
    stages = ["pass", "solve", *(["loops"] if report["loops"] is not None else []), "outputs"]
    assert list(peaks) == stages
    assert 100 < peaks["pass"] and list(peaks.values()) == sorted(peaks.values())
    assert peaks["outputs"] < 4096


def test_run_reports_degeneracy_and_loops(run_no_gnss: Path) -> None:
    report = json.loads((run_no_gnss / "run.json").read_text(), parse_constant=_no_nan)
    nodes = report["counts"]["nodes"]
    per_scan = report["degeneracy"]["per_scan"]
    assert len(per_scan["smallest_eigenvalue"]) == len(per_scan["direction"]) == nodes
    assert report["degeneracy"]["scans_measured"] >= nodes - 3
    assert report["degeneracy"]["smallest_eigenvalue"]["min"] > 0
    assert report["imu"] is None  # the IMU factors are opt-in; its prediction is not
    assert report["counts"]["imu_predicted_scans"] >= nodes - 3  # all but the first scans
    # KISS-ICP's coarse matching slips now and then (bench_run: 42 of 1,700 scans on the low
    # row); a guard that fired on most scans would mean its bound or frames were wrong
    assert 0 <= report["counts"]["kiss_icp_jumps"] <= nodes // 20
    assert report["submaps"] < 3 and report["loops"] is None  # too short a drive to close


def test_imu_factors_when_enabled_beside_the_default_prediction(
    sim_row: Path, tmp_path: Path
) -> None:
    config = tmp_path / "imu.yaml"
    config.write_text("imu: {enabled: true}\n")
    out = tmp_path / "run"
    report = run_slam(
        [str(sim_row / "run.bag"), "--out", str(out), "--no-gnss", "--config", str(config)]
    )
    nodes = report["counts"]["nodes"]
    imu = report["imu"]
    assert imu["keyframes"] == pytest.approx(report["data_seconds"] + 1, abs=2)  # one per second
    assert imu["factors"] == imu["keyframes"] - 1 and imu["uncovered_intervals"] == 0
    assert imu["gravity"] == pytest.approx(9.81, abs=0.05)
    assert report["counts"]["imu_predicted_scans"] >= nodes - 3  # all but the first scans
    assert report["graph"]["factors"] == nodes + imu["factors"] + 2  # prior, odometry, IMU, V0, B0
    m = errors(out, sim_row, "start")
    assert m["global_error"]["mean"] < 0.1 and m["per_second"]["total"] < 0.03


def _no_nan(name: str) -> None:
    raise ValueError(f"run.json holds {name}, which is not JSON")


def test_pose_stamps_describe_the_sweep_end(run_no_gnss: Path, sim_row: Path) -> None:
    """The evaluation's offset estimator finds our stamps within 10 ms of the truth: stamping
    with header.stamp (the sweep start) would be 100 ms off."""
    est = read_trajectory(run_no_gnss / "trajectory_tum.txt")
    ref = read_trajectory(sim_row / "reference_tum.txt")
    found = evaluate(est, ref, EvaluationOptions(align="start", time_offset=None))
    assert abs(found.time_offset) <= 0.010, found.time_offset
    header_stamped = est.subset(np.arange(len(est)))
    header_stamped.stamps = header_stamped.stamps - 0.1
    late = evaluate(header_stamped, ref, EvaluationOptions(align="start", time_offset=None))
    assert abs(late.time_offset - 0.1) <= 0.010  # the estimator does see such an error


def test_accuracy_without_gnss(run_no_gnss: Path, sim_row: Path) -> None:
    """Targets on 130 m: mean <= 0.3 m, final <= 0.5 m, per-second <= 0.03 m. On this 14 m
    drive we ask for a third of the distance-free ones and twice the per-second one."""
    m = errors(run_no_gnss, sim_row, "start")
    assert m["global_error"]["mean"] <= 0.10, m["global_error"]
    assert m["global_error"]["final"] <= 0.17, m["global_error"]
    assert m["per_second"]["total"] <= 0.06, m["per_second"]


def test_accuracy_with_gnss_and_its_bookkeeping(run_gnss: Path, sim_row: Path) -> None:
    report = json.loads((run_gnss / "run.json").read_text())
    gnss = report["gnss"]
    assert report["frame"] == "enu" and gnss["used"] > 50  # RTK fixed, in the headland
    assert gnss["by_reason"]["std above 0.1 m"] > 30  # RTK float between the panels: rejected
    assert sum(gnss["by_reason"].values()) == gnss["fixes"]
    meta = json.loads((sim_row / "meta.json").read_text())
    assert gnss["origin"]["latitude"] == pytest.approx(meta["origin"]["lat"])
    assert gnss["lever_arm"] == meta["lever_arm"]
    m = errors(run_gnss, sim_row, "none")  # in ENU: no alignment at all
    assert m["global_error"]["mean"] <= 0.10, m["global_error"]
    odometry = read_trajectory(run_gnss / "odometry_tum.txt")
    assert len(odometry) == report["counts"]["nodes"]


def test_dropout_fixes_are_counted_not_used(sim_row: Path, tmp_path: Path) -> None:
    report = run_slam(
        [
            str(sim_row / "run.bag"),
            "--out",
            str(tmp_path),
            "--gnss-dropout",
            "time:5-10",
            "--gnss-dropout",
            "time:8-12",
        ]
    )
    by_reason = report["gnss"]["by_reason"]
    assert by_reason["dropout time:5-10"] == pytest.approx(50, abs=2)
    assert by_reason["dropout time:8-12"] == pytest.approx(20, abs=2)  # the union: 8-10 once
    assert report["gnss"]["dropout"] == ["time:5-10", "time:8-12"]


def test_evaluate_takes_a_run_folder_and_finds_its_reference(
    run_no_gnss: Path, sim_row: Path, tmp_path: Path
) -> None:
    result = CliRunner().invoke(app, ["evaluate", str(run_no_gnss), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "reference_tum.txt" in result.output
    assert_metrics_match_the_truth(json.loads((tmp_path / "metrics.json").read_text()), sim_row)


def assert_metrics_match_the_truth(metrics: dict, sim: Path) -> None:
    """The folder's metrics against the simulator's truth: every reference epoch of the drive
    evaluated, centimetres off where a mapper that stood still or slid would be metres off."""
    ref = read_trajectory(sim / "reference_tum.txt")
    assert metrics["alignment"] == "start"
    assert metrics["epochs"] >= 0.95 * len(ref.stamps)
    assert metrics["duration_s"] == pytest.approx(ref.stamps[-1] - ref.stamps[0], abs=0.5)
    assert 0.005 < metrics["ape"]["mean"] <= 0.10 and metrics["ape"]["max"] <= 0.20
    assert metrics["global_error"]["final"] <= 0.17
    assert metrics["per_second"]["total"] <= 0.06 and metrics["rpe"]["mean"] < 0.005


def test_trajectory_has_no_jump_at_submap_boundaries(run_gnss: Path, sim_row: Path) -> None:
    report = json.loads((run_gnss / "run.json").read_text())
    assert report["submaps"] >= 2
    est = read_trajectory(run_gnss / "trajectory_tum.txt")
    ref = read_trajectory(sim_row / "reference_tum.txt")
    m = associate(est, ref)
    step_err = np.linalg.norm(np.diff(m.est.positions - m.ref.positions, axis=0), axis=1)
    assert step_err.max() < 0.05


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.bag"], "no such file"),
        (["BAG", "--gnss-dropout", "when:3"], "unknown GNSS dropout"),
        (["BAG", "--filter", "nonesuch"], "nonesuch"),
        (["BAG", "--config", "missing.yaml"], "no such config file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    args: list[str], message: str, sim_row: Path, tmp_path: Path
) -> None:
    args = [str(sim_row / "run.bag") if a == "BAG" else a for a in args]
    result = CliRunner().invoke(app, ["run", *args, "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "out" / "run.json").exists()


def test_pre_filters_run_in_the_mapper(sim_row: Path, tmp_path: Path) -> None:
    report = run_slam(
        [str(sim_row / "run.bag"), "--out", str(tmp_path), "--no-gnss", "--filter", "min_height"]
    )
    (entry,) = report["filters"]
    assert entry["filter"] == "min_height" and 0.05 < entry["kept_fraction"] < 0.95
    assert report["counts"]["points_kept"] < report["counts"]["points"]
    assert report["seconds"]["filter"] > 0


def test_the_bag_is_closed_before_the_graph(
    sim_row: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A long bag's index is large (about 100 MB for 40 minutes): the back end runs without it."""
    import slam.cli.run as run_command
    from slam.mapper import Mapper

    open_now: list[object] = []
    real_open, real_back_end = run_command.open_source, Mapper.back_end

    @contextmanager
    def tracked(*args, **kwargs):
        with real_open(*args, **kwargs) as source:
            open_now.append(source)
            yield source
        open_now.remove(source)

    sources_open_at_back_end: list[int] = []

    def back_end(self, *args, **kwargs):
        sources_open_at_back_end.append(len(open_now))
        return real_back_end(self, *args, **kwargs)

    monkeypatch.setattr(run_command, "open_source", tracked)
    monkeypatch.setattr(Mapper, "back_end", back_end)
    config = tmp_path / "short.yaml"
    config.write_text("input:\n  max_scans: 60\n")
    bag, out = str(sim_row / "run.bag"), str(tmp_path / "run")
    result = CliRunner().invoke(
        app, ["run", bag, "--out", out, "--config", str(config), "--no-gnss"]
    )
    assert result.exit_code == 0, result.output
    assert sources_open_at_back_end == [0]
