from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from tests.bagmaker import write_sensor_bag

runner = CliRunner()


def info_json(*paths: Path) -> dict:
    result = runner.invoke(app, ["info", *map(str, paths), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def counts(info: dict) -> dict[str, int]:
    return {t["topic"]: t["count"] for t in info["topics"]}


@pytest.mark.parametrize("fmt", ["ros1", "ros2-sqlite3", "ros2-mcap"])
@pytest.mark.parametrize(
    "driver,time_name,unit",
    [
        ("ouster", "t", "ns"),
        ("velodyne", "time", "s"),
        ("hesai", "timestamp", "s"),
        ("livox", "offset_time", "ns"),
    ],
)
def test_info_reports_topics_and_cloud_layout(
    tmp_path: Path, fmt: str, driver: str, time_name: str, unit: str
) -> None:
    path = tmp_path / ("run.bag" if fmt == "ros1" else "run")
    write_sensor_bag(path, fmt, driver=driver, scans=8)
    info = info_json(path)
    assert info["format"] == fmt
    assert counts(info) == {"/fix": 16, "/imu": 80, "/points": 8}
    cloud = next(t for t in info["topics"] if t["topic"] == "/points")
    assert cloud["type"] == "sensor_msgs/msg/PointCloud2"
    assert cloud["cloud"]["time_field"]["name"] == time_name
    assert cloud["cloud"]["time_field"]["unit"] == unit
    assert cloud["cloud"]["points"] == {"min": 64, "median": 64, "max": 64}
    assert cloud["cloud"]["valid_points"]["max"] == 54  # every 7th point is NaN
    assert cloud["cloud"]["sampled"] == 8
    assert info["duration_s"] == pytest.approx(3.05, abs=1e-6)  # first IMU to last fix
    imu = next(t for t in info["topics"] if t["topic"] == "/imu")
    assert imu["rate_hz"] == pytest.approx(
        79 / info["duration_s"], rel=1e-3
    )  # intervals per second


def test_info_human_output(tmp_path: Path) -> None:
    path = tmp_path / "run.bag"
    write_sensor_bag(path, "ros1", scans=3)
    result = runner.invoke(app, ["info", str(path)])
    assert result.exit_code == 0
    for text in (
        "/points",
        "sensor_msgs/msg/PointCloud2",
        "t (Ouster, ns, from sweep start)",
        "points/scan min 64",
    ):
        assert text in result.output


def test_help_lists_commands_with_examples() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "info" in result.output
    result = runner.invoke(app, ["info", "--help"])
    assert (
        result.exit_code == 0
        and "Examples" in result.output
        and "slam info run.bag" in result.output
    )


def test_shared_evo_bags(shared_data: Path) -> None:
    evo = shared_data / "evo"
    assert counts(info_json(evo / "ROS_example.bag")) == {
        "groundtruth": 12765,
        "ORB-SLAM": 8362,
        "S-PTAM": 5439,
    }
    assert counts(info_json(evo / "tf_example")) == {"/tf": 517, "/tf_static": 1}
    assert counts(info_json(evo / "nav2_turtlebot.mcap"))["/odom"] == 2639


def test_shared_kitti_drive(shared_data: Path) -> None:
    info = info_json(shared_data / "kitti_raw_2011_09_26_drive_0005")
    assert info["format"] == "kitti-raw"
    assert counts(info)["velodyne_points"] == 154
    cloud = info["topics"][0]["cloud"]
    assert 100_000 < cloud["points"]["median"] < 130_000
