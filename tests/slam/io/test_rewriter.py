from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io import Scan, open_source
from slam.io.bag_source import BagSource
from slam.io.pointcloud2 import subset_cloud
from slam.io.rewriter import rewrite_bag
from slam.io.scan_decoding import decode_pointcloud2
from tests.bagmaker import write_sensor_bag


def all_messages(path: Path) -> list[tuple[str, str, int, bytes]]:
    with BagSource([path]) as source:
        return [
            (c.topic, c.msgtype, t, bytes(raw))
            for c, t, raw in source.raw_messages(list(source.reader.connections))
        ]


@pytest.mark.parametrize("fmt", ["ros1", "ros2-sqlite3", "ros2-mcap"])
def test_rewrite_replaces_only_the_cloud_topic(tmp_path: Path, fmt: str) -> None:
    src = tmp_path / ("in.bag" if fmt == "ros1" else "in")
    dst = tmp_path / ("out.bag" if fmt == "ros1" else "out")
    write_sensor_bag(src, fmt, driver="ouster", scans=6)

    with BagSource([src]) as source:
        typestore = source.typestore

        def keep_high_points(msg):
            scan = decode_pointcloud2(msg, InputConfig(), "t")
            return subset_cloud(typestore, msg, scan.source_index[scan.points[:, 2] > 0], "t")

        stats = rewrite_bag(source, dst, "/points", keep_high_points)
    assert stats.replaced == 6 and stats.messages == 6 + 60 + 12

    before, after = all_messages(src), all_messages(dst)
    assert [(t, m, s) for t, m, s, _ in before] == [(t, m, s) for t, m, s, _ in after]
    for (topic, _, _, raw_in), (_, _, _, raw_out) in zip(before, after, strict=True):
        if topic != "/points":
            assert raw_in == raw_out
        else:
            assert raw_in != raw_out
    with open_source([src]) as a, open_source([dst]) as b:
        scans_in = [r for r in a.records(["scan"]) if isinstance(r, Scan)]
        scans_out = [r for r in b.records(["scan"]) if isinstance(r, Scan)]
        assert b.format == fmt
    for s_in, s_out in zip(scans_in, scans_out, strict=True):
        assert s_out.stamp == s_in.stamp and s_out.frame_id == s_in.frame_id
        high = s_in.points[:, 2] > 0
        np.testing.assert_array_equal(s_out.points, s_in.points[high])
        np.testing.assert_array_equal(s_out.time, s_in.time[high])
        np.testing.assert_array_equal(s_out.ring, s_in.ring[high])


def test_rewrite_without_replacement_is_identical(tmp_path: Path) -> None:
    src, dst = tmp_path / "in.bag", tmp_path / "out.bag"
    write_sensor_bag(src, "ros1", scans=3)
    with BagSource([src]) as source:
        stats = rewrite_bag(source, dst, "/points", lambda msg: None)
    assert stats.replaced == 0
    assert all_messages(src) == all_messages(dst)


def test_failed_rewrite_leaves_no_output(tmp_path: Path) -> None:
    src, dst = tmp_path / "in.bag", tmp_path / "out.bag"
    write_sensor_bag(src, "ros1", scans=3)

    def boom(msg):
        raise RuntimeError("filter crashed")

    with BagSource([src]) as source, pytest.raises(RuntimeError):
        rewrite_bag(source, dst, "/points", boom)
    assert list(tmp_path.iterdir()) == [src]
    with (
        BagSource([src]) as source,
        pytest.raises(SlamError, match="'/imu' is sensor_msgs/msg/Imu"),
    ):
        rewrite_bag(source, dst, "/imu", lambda msg: None)
