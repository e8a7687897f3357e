from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.io import GnssFix, ImuSample, Scan, open_source
from slam.io.bag_writer import BagWriter
from slam.io.records import COVARIANCE_TYPE_DIAGONAL_KNOWN, STATUS_GBAS_FIX

OUSTER = np.dtype(
    [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("t", "<u4"), ("ring", "<u2")]
)


@pytest.mark.parametrize("fmt", ["ros1", "ros2-sqlite3", "ros2-mcap"])
def test_written_records_read_back(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / ("b.bag" if fmt == "ros1" else "b")
    pts = np.zeros(10, OUSTER)
    pts["x"] = np.arange(1, 11)
    pts["t"] = np.arange(10) * 1000
    pts["ring"] = np.arange(10) % 4
    imu = ImuSample(
        stamp=1.005,
        angular_velocity=np.array([0.1, 0.2, 0.3]),
        linear_acceleration=np.array([0, 0, 9.8]),
        frame_id="imu",
    )
    fix = GnssFix(
        stamp=1.01,
        latitude=48.0,
        longitude=11.0,
        altitude=500.0,
        status=STATUS_GBAS_FIX,
        covariance=np.diag([1e-4, 1e-4, 4e-4]),
        covariance_type=COVARIANCE_TYPE_DIAGONAL_KNOWN,
        frame_id="gps",
    )
    with BagWriter(path, fmt) as writer:
        writer.write_cloud("/ouster/points", 1.0, "os_sensor", pts, record_time=1.1)
        writer.write_imu("/ouster/imu", imu)
        writer.write_gnss("/fix", fix)
        assert not path.exists()  # only complete bags appear
    with open_source([path]) as source:
        records = list(source.records())
    scan, got_imu, got_fix = records
    assert (
        isinstance(scan, Scan) and isinstance(got_imu, ImuSample) and isinstance(got_fix, GnssFix)
    )
    np.testing.assert_array_equal(scan.points[:, 0], np.arange(1, 11))
    np.testing.assert_allclose(scan.time, np.arange(10) * 1e-6)
    np.testing.assert_array_equal(got_imu.angular_velocity, imu.angular_velocity)
    assert got_imu.orientation is None
    assert (got_fix.latitude, got_fix.status, got_fix.covariance_type) == (48.0, STATUS_GBAS_FIX, 2)
    np.testing.assert_array_equal(got_fix.covariance, fix.covariance)


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "b.bag"
    with pytest.raises(RuntimeError), BagWriter(path, "ros1") as writer:
        writer.write_cloud("/p", 1.0, "l", np.zeros(3, OUSTER))
        raise RuntimeError("simulation crashed")
    assert list(tmp_path.iterdir()) == []
