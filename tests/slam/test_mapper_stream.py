"""The mapper on a stream it is handed: a scan older than its predecessor (a recording whose
clock jumped back, past the reader's reorder window) is skipped and counted, not fatal."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.config import SlamConfig
from slam.io.records import Scan
from slam.io.source import StreamStats, TopicInfo
from slam.mapper import Mapper, seconds_per_scan
from tests.slam.odometry.test_gaussian_map import box_scene


class ListSource:
    path = Path("synthetic")
    format = "synthetic"

    def __init__(self, scans: list[Scan]) -> None:
        self.scans = scans
        self.stats = StreamStats()

    def topics(self) -> list[TopicInfo]:
        return [TopicInfo("/points", "sensor_msgs/msg/PointCloud2", len(self.scans))]

    def records(self, kinds):  # noqa: ANN001, ANN201 - the Source protocol
        yield from self.scans


def test_a_scan_older_than_the_last_is_skipped_and_counted() -> None:
    world = box_scene()
    scans = []
    for i in range(12):
        local = world - [0.1 * i, 0.0, 0.0]  # driving 1 m/s along x, no rotation
        scans.append(Scan(100.0 + 0.1 * i, local))  # no per-point time: no deskew
    scans.insert(6, Scan(100.15, scans[1].points))
    config = SlamConfig()
    config.gnss.enabled = False
    result = Mapper(config).run(ListSource(scans))
    assert result.counts["out_of_order_scans"] == 1
    assert result.counts["nodes"] == 12
    assert np.all(np.diff(result.stamps) > 0)
    np.testing.assert_allclose(result.poses[-1][:3, 3], [1.1, 0.0, 0.0], atol=0.05)


def test_a_scan_with_nothing_in_range_keeps_the_motion() -> None:
    """Driving 0.1 m a scan, scan 5 has no point within max_range: it still gets a node, put
    where the constant velocity carries it (0.5 m, not left at the previous 0.4 m), and it is
    counted. The final pose alone cannot show this (the next scans' matching mends it), so
    every node is checked, to 5 mm (the refinement is good to a millimetre on this box).
    The double step after an empty scan (KISS-ICP's reference not carried on) is absorbed
    by the refinement here; tests/slam/odometry/test_odometry_range.py checks that exactly."""
    world = box_scene()
    scans = [Scan(100.0 + 0.1 * i, world - [0.1 * i, 0.0, 0.0]) for i in range(10)]
    scans[5] = Scan(100.5, np.array([[500.0, 0.0, 0.0]] * 200))  # all beyond max_range
    config = SlamConfig()
    config.gnss.enabled = False
    result = Mapper(config).run(ListSource(scans))
    assert result.counts["nodes"] == 10
    assert result.counts["out_of_range_scans"] == 1
    positions = np.array([pose[:3, 3] for pose in result.poses])
    expected = np.array([[0.1 * i, 0.0, 0.0] for i in range(10)])
    np.testing.assert_allclose(positions, expected, atol=0.005)


def test_seconds_per_scan_in_equal_runs_of_the_scans() -> None:
    clock = np.r_[0.0, np.cumsum([1.0] * 10 + [2.0] * 10)].tolist()  # the start, then each scan
    assert seconds_per_scan(clock, 2) == [1.0, 2.0]
    assert seconds_per_scan(clock[:2], 10) == []  # fewer scans than parts: nothing to tell
