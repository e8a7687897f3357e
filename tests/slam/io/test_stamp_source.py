"""`input.stamp_source: record`: every message is stamped with the bag's record time, a sweep
ending then, for drivers whose header stamps go backwards or repeat."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.config.input import InputConfig
from slam.io.bag_source import BagSource
from slam.io.records import ImuSample, Scan
from tests.bagmaker import RawBag, imu_msg, scene_cloud

XYZ = np.random.default_rng(0).uniform(2, 20, (50, 3))
OFFSETS = np.linspace(0.0, 0.08, 50)


def test_record_time_stamps_every_message(tmp_path: Path) -> None:
    path = tmp_path / "stuck.bag"
    with RawBag(path, "ros1") as bag:
        for k in range(3):  # the driver's clock is stuck at 7 s
            cloud = scene_cloud(bag.ts, 7.0, XYZ, ("time", "f4"), OFFSETS)
            bag.write("/points", "sensor_msgs/msg/PointCloud2", cloud, 10.1 + 0.1 * k)
            imu = imu_msg(bag.ts, 7.0, np.zeros(3), np.array([0.0, 0.0, 9.8]))
            bag.write("/imu", "sensor_msgs/msg/Imu", imu, 10.15 + 0.1 * k)
    with BagSource([path], InputConfig(stamp_source="record")) as source:
        records = list(source.records(["scan", "imu"]))
    scans = [r for r in records if isinstance(r, Scan)]
    assert [r.stamp for r in records] == pytest.approx([10.1, 10.15, 10.2, 10.25, 10.3, 10.35])
    assert [type(r) for r in records[:2]] == [Scan, ImuSample]
    for scan in scans:  # the sweep ends at its record time, its offsets kept
        assert scan.sweep_start + scan.time.max() == pytest.approx(scan.stamp)
        np.testing.assert_allclose(scan.time, OFFSETS, atol=1e-7)
    with BagSource([path], InputConfig()) as source:
        assert {r.stamp for r in source.records(["scan", "imu"])} == {7.0}
