"""`slam run` on inputs that would map garbage unchecked: each is refused in one line that names the
setting and what the input holds (and writes nothing), or runs with one warning line per kind
of loss and its count in run.json."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from slam.cli import app
from slam.config import SlamConfig
from slam.study.cells import BagInput
from slam.study.tasks import front_end_task
from tests.bagmaker import RawBag, box_scene, imu_msg, scene_cloud
from tests.slam.cli.test_cli_bad_input import assert_one_line_error

T0 = 1_700_000_000.25
NS_OFFSETS = np.linspace(0.0, 1e8, 3000)  # Ouster's nanoseconds since the sweep start
CHEAP = "loops: {enabled: false}\noutput: {plots: false}\n"


def write_bag(
    path: Path,
    scans: int = 4,
    scale: float = 1.0,
    time_field: tuple[str, str] = ("t", "u4"),
    times: Callable[[float], np.ndarray] = lambda stamp: NS_OFFSETS,
    stamps: list[float] | None = None,
    imu: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
    imu_clock: float = 0.0,
) -> Path:
    """Scans of a box scene driven through at 1 m/s (sizes × `scale`), recorded 0.13 s after
    their stamps (`stamps`: header stamps, default 10 Hz); with `imu(k)`, 100 Hz samples stamped
    `imu_clock` s off the scans' clock."""
    world = box_scene(np.random.default_rng(0))
    with RawBag(path, "ros1") as bag:
        for k in range(scans):
            stamp = T0 + 0.1 * k if stamps is None else stamps[k]
            xyz = (world - [0.1 * k, 0.0, 0.0]) * scale
            cloud = scene_cloud(bag.ts, stamp, xyz, time_field, times(stamp))
            bag.write("/points", "sensor_msgs/msg/PointCloud2", cloud, T0 + 0.1 * k + 0.13)
        for k in range(10 * scans if imu else 0):
            gyro, acc = imu(k)
            msg = imu_msg(bag.ts, T0 + imu_clock + 0.01 * k, gyro, acc)
            bag.write("/imu", "sensor_msgs/msg/Imu", msg, T0 + 0.01 * k + 0.002)
    return path


def slam_run(tmp_path: Path, bag: Path, config: str = ""):
    (tmp_path / "c.yaml").write_text(CHEAP + config)
    args = ["run", str(bag), "--out", str(tmp_path / "out"), "-c", str(tmp_path / "c.yaml")]
    return CliRunner().invoke(app, args)


def assert_refused(result, tmp_path: Path, *fragments: str) -> None:
    """One error line (the progress bar aside) and no output folder."""
    kept = "\n".join(line for line in result.output.splitlines() if "━" not in line)
    assert_one_line_error(SimpleNamespace(exit_code=result.exit_code, output=kept), *fragments)
    assert not (tmp_path / "out").exists()


def warnings_of(result) -> list[str]:
    return [line for line in result.output.splitlines() if line.startswith("warning: ")]


def report(tmp_path: Path, result) -> dict:
    assert result.exit_code == 0, result.output
    return json.loads((tmp_path / "out" / "run.json").read_text())


def nan_every_third(k: int) -> tuple[np.ndarray, np.ndarray]:
    gyro = np.full(3, np.nan) if k % 3 == 0 else np.zeros(3)
    return gyro, np.array([0.0, 0.0, 9.81])


def test_no_point_within_the_ranges_is_refused(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "near.bag", scans=3, scale=0.1)  # every point within 1.2 m
    assert_refused(
        slam_run(tmp_path, bag),
        tmp_path,
        "near.bag",
        "every one of 3 scans",
        "odometry.min_range 1.5 m .. max_range 80 m",
        "their points lie at 0.156-1.13 m",
    )


def test_min_range_beyond_max_range_is_refused(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.bag", scans=2)
    assert_refused(
        slam_run(tmp_path, bag, "odometry: {min_range: 5, max_range: 3}\n"),
        tmp_path,
        "c.yaml",
        "odometry.max_range: must be greater than odometry.min_range (5 m)",
    )


def test_fewer_than_two_usable_scans_says_which_and_why(tmp_path: Path) -> None:
    """One point count for a scan too thin to register, before the range crop and after: the
    third scan's 75 points in range are as few as the second's 60."""
    bag = tmp_path / "few.bag"
    world = box_scene(np.random.default_rng(0))
    thin_in_range = np.vstack([world[:75], world[:100] * 0.1])  # 100 points within 1.2 m
    with RawBag(bag, "ros1") as b:
        for k, xyz in enumerate([world, world[:60], thin_in_range]):
            cloud = scene_cloud(b.ts, T0 + 0.1 * k, xyz, ("t", "u4"), NS_OFFSETS[: len(xyz)])
            b.write("/points", "sensor_msgs/msg/PointCloud2", cloud, T0 + 0.1 * k + 0.13)
    assert_refused(
        slam_run(tmp_path, bag),
        tmp_path,
        "few.bag: fewer than two usable scans of 3 read",
        "1 with fewer than 100 points",
        "1 with fewer than 100 points within odometry.min_range 1.5 m .. max_range 80 m",
    )


def test_absolute_nanoseconds_in_float64_are_read_as_such(tmp_path: Path) -> None:
    bag = write_bag(
        tmp_path / "hesai.bag",
        scans=3,
        time_field=("timestamp", "f8"),
        times=lambda stamp: np.round(stamp * 1e9 + NS_OFFSETS),
    )
    result = slam_run(tmp_path, bag)
    assert report(tmp_path, result)["data_seconds"] == pytest.approx(0.2, abs=1e-3)
    first = (tmp_path / "out" / "trajectory_tum.txt").read_text().split()[0]
    assert float(first) == pytest.approx(T0 + 0.1, abs=1e-3)  # the sweep's end, in seconds


def test_a_time_field_that_fits_no_unit_is_refused(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "odd.bag", scans=2, times=lambda stamp: np.linspace(0, 4e9, 3000))
    assert_refused(
        slam_run(tmp_path, bag),
        tmp_path,
        "odd.bag: topic '/points'",
        "time field 't' fits no unit",
        "span 4e+09",
        "input.time_field",
    )


def test_repeated_stamps_are_counted_and_record_time_keeps_the_scans(tmp_path: Path) -> None:
    """A driver that stamps every third sweep again (the reorder window sorts them, and the
    repeats are dropped); with input.stamp_source: record every scan is kept."""
    stamps = [T0 + 0.1 * (k % 3) for k in range(6)]
    bag = write_bag(tmp_path / "repeat.bag", scans=6, stamps=stamps)
    result = slam_run(tmp_path, bag)
    run = report(tmp_path, result)
    assert run["counts"]["out_of_order_scans"] == 3 and run["counts"]["nodes"] == 3
    (line,) = warnings_of(result)
    assert "3 of 6 scans dropped" in line and "input.stamp_source: record" in line
    assert run["warnings"] == [line.removeprefix("warning: ")]

    result = slam_run(tmp_path, bag, "input: {stamp_source: record}\n")
    run = report(tmp_path, result)
    assert run["counts"]["nodes"] == 6 and warnings_of(result) == [] and run["warnings"] == []


def test_nan_imu_samples_are_skipped_and_counted(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "nan.bag", scans=3, imu=nan_every_third)
    result = slam_run(tmp_path, bag, "imu: {enabled: true}\n")
    counts = report(tmp_path, result)["counts"]
    assert (counts["imu_samples"], counts["imu_bad_samples"]) == (30, 10)
    assert warnings_of(result) == ["warning: 10 of 30 IMU samples skipped: NaN or inf readings"]


def test_an_unusable_imu_is_named_and_refused_only_where_its_factors_are_asked_for(
    tmp_path: Path,
) -> None:
    bag = write_bag(tmp_path / "dead.bag", scans=3, imu=lambda k: (np.full(3, np.nan),) * 2)
    assert_refused(
        slam_run(tmp_path, bag, "imu: {enabled: true}\n"),
        tmp_path,
        "dead.bag",
        "imu.enabled",
        "all 30 IMU samples hold NaN or inf",
    )
    result = slam_run(tmp_path, bag)
    assert report(tmp_path, result)["counts"]["imu_bad_samples"] == 30
    assert warnings_of(result) == [
        "warning: IMU unusable: all 30 samples hold NaN or inf readings; mapped without it"
    ]


def test_a_study_front_end_skips_nan_imu_samples(tmp_path: Path) -> None:
    """A study maps in Dask workers through the same front end: the samples are skipped there
    too (a native assertion would kill the worker)."""
    bag = write_bag(tmp_path / "nan.bag", scans=3, imu=nan_every_third)
    base = SlamConfig().model_dump(mode="json")
    info = front_end_task(BagInput("nan", (bag,), (), None, False, "x"), "", base, tmp_path)
    assert not info.cached and (tmp_path / "front_end").is_dir()


def test_a_scan_stamped_decades_before_the_others_is_warned_about(tmp_path: Path) -> None:
    """A first scan stamped 0 (1970): the drive would span 1.7e9 s without a word."""
    stamps = [0.0] + [T0 + 0.1 * k for k in range(1, 4)]
    bag = write_bag(tmp_path / "zero.bag", scans=4, stamps=stamps)
    result = slam_run(tmp_path, bag)
    counts = report(tmp_path, result)["counts"]
    assert counts["scan_gaps"] == 1 and counts["longest_scan_gap_at"] == 1
    (line,) = warnings_of(result)
    assert "1 gaps between scans longer than 10 sweeps" in line and "before scan 1" in line
    assert "input.stamp_source: record" in line


def test_an_imu_on_another_clock_is_refused_where_its_factors_are_asked_for(
    tmp_path: Path,
) -> None:
    bag = write_bag(tmp_path / "clock.bag", scans=3, imu=lambda k: (np.zeros(3), np.r_[0, 0, 9.81]),
                    imu_clock=-3600.0)  # fmt: skip
    assert_refused(
        slam_run(tmp_path, bag, "imu: {enabled: true}\n"),
        tmp_path,
        "clock.bag",
        "none of the 30 IMU samples",
        "falls within the scans",
    )


def test_one_garbled_sweep_later_in_the_drive_is_skipped_and_counted(tmp_path: Path) -> None:
    """Its times fit no unit, unlike the scans before it: one scan lost, not the whole run
    (the first scan's misfit is still refused: there is nothing to tell a glitch from a unit)."""
    garbled = T0 + 0.2
    bag = write_bag(
        tmp_path / "glitch.bag",
        scans=5,
        times=lambda stamp: np.linspace(0, 4e9, 3000) if stamp == garbled else NS_OFFSETS,
    )
    result = slam_run(tmp_path, bag)
    counts = report(tmp_path, result)["counts"]
    assert counts["bad_time_scans"] == 1 and counts["nodes"] == 4
    (line,) = warnings_of(result)
    assert line.startswith("warning: 1 of 5 scans skipped") and "input.time_field" in line


def test_a_bag_with_two_clouds_is_mapped_once_the_topic_is_named(tmp_path: Path) -> None:
    """The error names the option that chooses, and `slam run` has it."""
    bag = tmp_path / "two.bag"
    rng = np.random.default_rng(4)
    with RawBag(bag, "ros1") as b:
        for k in range(4):
            for topic in ("/front/points", "/rear/points"):
                xyz = box_scene(rng) + [0.05 * k, 0.0, 0.0]
                cloud = scene_cloud(b.ts, T0 + 0.1 * k, xyz, ("t", "u4"), NS_OFFSETS)
                b.write(topic, "sensor_msgs/msg/PointCloud2", cloud, T0 + 0.1 * k + 0.13)
    assert_refused(
        slam_run(tmp_path, bag),
        tmp_path,
        "(/front/points, /rear/points); choose one with --scan-topic",
    )
    (tmp_path / "c.yaml").write_text(CHEAP)
    args = ["run", str(bag), "--out", str(tmp_path / "out"), "-c", str(tmp_path / "c.yaml")]
    result = CliRunner().invoke(app, [*args, "--scan-topic", "/rear/points"])
    assert result.exit_code == 0, result.output
    config = yaml.safe_load((tmp_path / "out" / "config.yaml").read_text())
    assert config["input"]["scan_topic"] == "/rear/points"
    assert json.loads((tmp_path / "out" / "run.json").read_text())["counts"]["nodes"] == 4
