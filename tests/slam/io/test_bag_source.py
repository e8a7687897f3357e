from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io import GnssFix, ImuSample, Scan, open_source
from slam.io.source import StreamStats, reorder_by_stamp
from tests.bagmaker import RawBag, make_cloud, write_sensor_bag

FORMATS = ["ros1", "ros2-sqlite3", "ros2-mcap"]


def bag_path(tmp_path: Path, fmt: str) -> Path:
    return tmp_path / ("run.bag" if fmt == "ros1" else "run")


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("driver", ["ouster", "velodyne", "hesai", "livox"])
def test_reader_yields_exact_records_in_stamp_order(tmp_path: Path, fmt: str, driver: str) -> None:
    path = bag_path(tmp_path, fmt)
    truth = write_sensor_bag(path, fmt, driver=driver)
    with open_source([path]) as source:
        assert source.format == fmt
        records = list(source.records())
    stamps = [r.stamp for r in records]
    assert stamps == sorted(stamps)
    scans = [r for r in records if isinstance(r, Scan)]
    imus = [r for r in records if isinstance(r, ImuSample)]
    fixes = [r for r in records if isinstance(r, GnssFix)]
    assert (len(scans), len(imus), len(fixes)) == (5, 50, 10)
    for scan, cloud in zip(scans, truth["clouds"], strict=True):
        assert scan.stamp == pytest.approx(cloud.stamp, abs=1e-9)  # header stamp, not record time
        np.testing.assert_array_equal(scan.points, cloud.xyz[cloud.valid])
        np.testing.assert_allclose(scan.time, cloud.time[cloud.valid], atol=1e-6)
        assert scan.topic == "/points"
    for imu, (stamp, gyro, acc) in zip(imus, truth["imu"], strict=True):
        assert imu.stamp == pytest.approx(stamp, abs=1e-9)
        np.testing.assert_array_equal(imu.angular_velocity, gyro)
        np.testing.assert_array_equal(imu.linear_acceleration, acc)
        assert imu.orientation is None  # covariance[0] == -1 flags it unknown
        np.testing.assert_array_equal(imu.angular_velocity_covariance, np.eye(3) * 1e-4)
    for fix, (stamp, lat, lon, alt, status) in zip(fixes, truth["gnss"], strict=True):
        assert fix.stamp == pytest.approx(stamp, abs=1e-9)
        assert fix.status == status
        if status < 0:  # the NO_FIX with NaN is kept, not dropped
            assert np.isnan(fix.latitude) and not fix.has_position
        else:
            assert (fix.latitude, fix.longitude, fix.altitude) == (lat, lon, alt)
            assert fix.horizontal_std == pytest.approx(0.01)
    assert source.stats.late == 0


def test_kinds_can_be_selected_and_missing_kinds_are_skipped(tmp_path: Path) -> None:
    path = tmp_path / "scans_only.bag"
    with RawBag(path, "ros1") as bag:
        for k in range(3):
            msg, _ = make_cloud(bag.ts, "ouster", 10.0 + 0.1 * k, np.random.default_rng(k))
            bag.write("/os/points", "sensor_msgs/msg/PointCloud2", msg, 10.05 + 0.1 * k)
    with open_source([path]) as source:
        assert [type(r).__name__ for r in source.records()] == ["Scan"] * 3
        assert source.resolve_topic("imu", required=False) is None
    with open_source([path]) as source:
        with pytest.raises(SlamError, match="no sensor_msgs/msg/Imu topic"):
            source.resolve_topic("imu")


def test_split_ros1_bag_reads_as_one(tmp_path: Path) -> None:
    parts = [tmp_path / "run_0.bag", tmp_path / "run_1.bag"]
    stamps = []
    for i, part in enumerate(parts):
        with RawBag(part, "ros1") as bag:
            for k in range(4):
                stamp = 100.0 + i * 0.4 + k * 0.1
                stamps.append(stamp)
                msg, _ = make_cloud(bag.ts, "velodyne", stamp, np.random.default_rng(k))
                bag.write("/velodyne_points", "sensor_msgs/msg/PointCloud2", msg, stamp + 0.1)
    with open_source(parts) as source:
        assert source.topics()[0].count == 8
        got = [r.stamp for r in source.records(["scan"])]
    np.testing.assert_allclose(got, stamps, atol=1e-9)


def test_out_of_order_header_stamps_are_sorted(tmp_path: Path) -> None:
    path = tmp_path / "late.bag"
    order = [1.0, 1.2, 1.1, 1.3, 1.5, 1.4]
    with RawBag(path, "ros1") as bag:
        for i, stamp in enumerate(order):
            msg, _ = make_cloud(bag.ts, "ouster", stamp, np.random.default_rng(i), width=4)
            bag.write("/p", "sensor_msgs/msg/PointCloud2", msg, 2.0 + 0.1 * i)
    with open_source([path]) as source:
        assert [round(r.stamp, 3) for r in source.records()] == sorted(order)
        assert source.stats.late == 0


def test_reorder_merges_streams_and_holds_little() -> None:
    stats = StreamStats()
    # clouds stamped at the sweep start but recorded 0.1 s later; the IMU recorded at once
    arrivals = []
    for k in range(10):
        arrivals += [("imu", 1.0 + 0.1 * k + 0.02 * j, f"imu{k}.{j}") for j in range(5)]
        arrivals.append(("cloud", 1.0 + 0.1 * k - 0.1, f"cloud{k}"))
    held = []

    def feed():
        for a in arrivals:
            held.append(a)
            yield a

    out = []
    for item in reorder_by_stamp(feed(), 1.0, stats, ["imu", "cloud"], jitter=0.05):
        out.append(item)
        waiting = [i for _, _, i in held if i not in out]
        assert (
            len(waiting) <= 20 and sum(w.startswith("cloud") for w in waiting) <= 2
        )  # not 1 s of data
    stamp = {i: t for _, t, i in arrivals}
    assert [stamp[i] for i in out] == sorted(stamp[i] for i in out) and stats.late == 0
    assert len(out) == len(arrivals)


def test_records_older_than_the_window_are_kept_and_counted() -> None:
    stats = StreamStats()
    items = [("a", t, f"item at {t}") for t in (0.0, 2.0, 5.0, 1.0, 6.0, 5.98)]
    out = list(reorder_by_stamp(items, 1.0, stats, ["a"], jitter=0.05))
    assert (
        sorted(out) == sorted(i for _, _, i in items) and stats.late == 1
    )  # 1.0 came after 2.0 left
    assert out.index("item at 5.98") < out.index("item at 6.0")  # within the jitter: sorted


def test_topic_selection_errors_name_the_choices(tmp_path: Path) -> None:
    path = tmp_path / "two.bag"
    with RawBag(path, "ros1") as bag:
        for topic in ("/a/points", "/b/points"):
            msg, _ = make_cloud(bag.ts, "ouster", 1.0, np.random.default_rng(0), width=4)
            bag.write(topic, "sensor_msgs/msg/PointCloud2", msg, 1.0)
    with (
        open_source([path]) as source,
        pytest.raises(SlamError, match=r"\(/a/points, /b/points\); choose one with --scan-topic"),
    ):
        list(source.records(["scan"]))
    with open_source([path], InputConfig(scan_topic="/c")) as source:
        with pytest.raises(
            SlamError, match=r"topic '/c' does not exist \(topics: /a/points, /b/points\)"
        ):
            list(source.records(["scan"]))
    with open_source([path], InputConfig(scan_topic="/b/points")) as source:
        assert [r.topic for r in source.records(["scan"])] == ["/b/points"]


def test_mcap_folder_without_metadata_and_empty_topics(tmp_path: Path) -> None:
    folder = tmp_path / "rec"
    with RawBag(folder, "ros2-mcap") as bag:
        msg, _ = make_cloud(bag.ts, "ouster", 1.0, np.random.default_rng(0), width=8)
        bag.write("/points", "sensor_msgs/msg/PointCloud2", msg, 1.1)
        bag.conns["/empty"] = bag.writer.add_connection(
            "/empty", "sensor_msgs/msg/Imu", typestore=bag.ts
        )
    (folder / "metadata.yaml").unlink()  # as some tools export MCAP
    with open_source([folder]) as source:
        assert source.format == "ros2-mcap" and source.duration() == 0.0
        assert [r.topic for r in source.records(["scan"])] == ["/points"]
        assert {t.name: t.count for t in source.topics()}["/empty"] == 0
        assert [r for r in source.records(["scan", "imu"]) if isinstance(r, ImuSample)] == []
