"""Every kind of bad input: one line naming the file, topic or field, exit code 2, no traceback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slam.cli import app
from tests.bagmaker import RawBag, make_cloud, write_sensor_bag

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def assert_one_line_error(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.strip().splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in lines[0]


def truncate(path: Path, fraction: float = 0.5) -> None:
    path.write_bytes(path.read_bytes()[: int(path.stat().st_size * fraction)])


def test_missing_file(tmp_path: Path) -> None:
    assert_one_line_error(run("info", str(tmp_path / "nope.bag")), "nope.bag", "no such file")


def test_not_a_bag(tmp_path: Path) -> None:
    fake = tmp_path / "notes.bag"
    fake.write_text("these are my notes\n")
    assert_one_line_error(run("info", str(fake)), "notes.bag", "not a readable ROS bag")
    folder = tmp_path / "empty"
    folder.mkdir()
    assert_one_line_error(
        run("info", str(folder)), "empty", "neither a ROS2 bag folder nor a KITTI"
    )


@pytest.mark.parametrize(
    "fmt,inner", [("ros1", ""), ("ros2-mcap", "run.mcap"), ("ros2-sqlite3", "run.db3")]
)
def test_truncated_bag(tmp_path: Path, fmt: str, inner: str) -> None:
    path = tmp_path / ("run.bag" if fmt == "ros1" else "run")
    write_sensor_bag(path, fmt)
    truncate(path / inner if inner else path)
    assert_one_line_error(run("info", str(path)), str(path), "not a readable ROS bag")


def test_topic_that_does_not_exist_lists_the_ones_that_do(tmp_path: Path) -> None:
    path = tmp_path / "run.bag"
    write_sensor_bag(path, "ros1", scans=2)
    assert_one_line_error(
        run("info", str(path), "--scan-topic", "/ouster/points"),
        "topic '/ouster/points' does not exist",
        "/fix, /imu, /points",
    )


def _bag_with_cloud(path: Path, edit) -> None:
    with RawBag(path, "ros1") as bag:
        msg, _ = make_cloud(bag.ts, "ouster", 5.0, np.random.default_rng(0), width=8)
        edit(msg)
        bag.write("/points", "sensor_msgs/msg/PointCloud2", msg, 5.1)


def test_cloud_without_xyz(tmp_path: Path) -> None:
    path = tmp_path / "noz.bag"
    _bag_with_cloud(path, lambda m: setattr(m, "fields", [f for f in m.fields if f.name != "z"]))
    assert_one_line_error(run("info", str(path)), "noz.bag", "topic '/points'", "no 'z' field")


def test_unknown_datatype(tmp_path: Path) -> None:
    path = tmp_path / "weird.bag"
    _bag_with_cloud(path, lambda m: setattr(m.fields[4], "datatype", 13))
    assert_one_line_error(run("info", str(path)), "topic '/points'", "field 't'", "datatype 13")


def test_big_endian_cloud(tmp_path: Path) -> None:
    path = tmp_path / "be.bag"
    _bag_with_cloud(path, lambda m: setattr(m, "is_bigendian", True))
    assert_one_line_error(run("info", str(path)), "topic '/points'", "big-endian")


def test_bad_config_names_the_key(tmp_path: Path) -> None:
    path = tmp_path / "run.bag"
    write_sensor_bag(path, "ros1", scans=1)
    config = tmp_path / "c.yaml"
    config.write_text("input:\n  scan_topik: /points\n")
    assert_one_line_error(
        run("info", str(path), "--config", str(config)), "c.yaml", "input.scan_topik", "unknown key"
    )
    config.write_text("input:\n  advanced: {sweep_period: -1}\n")
    assert_one_line_error(
        run("info", str(path), "-c", str(config)), "input.advanced.sweep_period", "greater than 0"
    )


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    result = run("--debug", "info", str(tmp_path / "nope.bag"))
    assert result.exit_code != 0 and result.exception is not None
    assert "no such file" in str(result.exception)


def test_compare_bad_spec_writes_nothing(tmp_path: Path) -> None:
    spec = tmp_path / "study.yaml"
    spec.write_text("name: s\nbags: [{simulate: sim.yaml}]\ngnss: [sometimes]\n")
    out = tmp_path / "out"
    assert_one_line_error(run("compare", str(spec), "--out", str(out)), "study.yaml", "gnss.0")
    assert not out.exists()
    assert_one_line_error(
        run("compare", str(tmp_path / "none.yaml"), "--out", str(out)),
        "none.yaml",
        "no such study spec",
    )
    spec.write_text("name: s\nbags: [{simulate: sim.yaml}]\n")
    assert_one_line_error(
        run("compare", str(spec), "--out", str(out)), "sim.yaml", "no such simulator config"
    )
    (tmp_path / "sim.yaml").write_text("drive: {speed: -1}\n")
    assert_one_line_error(run("compare", str(spec), "--out", str(out)), "sim.yaml", "drive.speed")
    assert not out.exists()


@pytest.mark.filterwarnings("default::slam.config.section.ConfigDeprecation")
def test_an_old_config_key_name_is_one_warning_line(tmp_path: Path) -> None:
    path = tmp_path / "run.bag"
    write_sensor_bag(path, "ros1", scans=1)
    config = tmp_path / "c.yaml"
    config.write_text("input:\n  reorder_window: 2.0\n")
    result = runner.invoke(app, ["info", str(path), "-c", str(config)])
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines() == [
        "warning: config: input.reorder_window is input.advanced.reorder_window; "
        "the old name still works"
    ]
