from __future__ import annotations

import numpy as np
import pytest

from slam.config.input import InputAdvanced, InputConfig, TimeFieldConfig
from slam.errors import SlamError
from slam.io.pointcloud2 import cloud_array, make_pointcloud2, subset_cloud
from slam.io.scan_decoding import decode_laserscan, decode_pointcloud2
from slam.io.stamps import stamp_to_sec
from tests.bagmaker import header, make_cloud, typestore

TS = typestore("ros2")


@pytest.mark.parametrize("driver", ["ouster", "velodyne", "hesai", "livox"])
@pytest.mark.parametrize("height,row_pad", [(1, 0), (4, 0), (4, 12)])
def test_driver_layouts_decode_exactly(driver: str, height: int, row_pad: int) -> None:
    rng = np.random.default_rng(3)
    msg, truth = make_cloud(
        TS, driver, 1_700_000_000.5, rng, width=16, height=height, row_pad=row_pad
    )
    scan = decode_pointcloud2(msg, InputConfig(), "test")
    v = truth.valid
    assert len(scan) == v.sum() < truth.xyz.shape[0]
    np.testing.assert_array_equal(scan.points, truth.xyz[v])
    np.testing.assert_array_equal(scan.intensity, truth.intensity[v])
    np.testing.assert_array_equal(scan.ring, truth.ring[v])
    np.testing.assert_allclose(scan.time, truth.time[v], atol=1e-6)
    np.testing.assert_array_equal(scan.source_index, np.flatnonzero(v))
    assert scan.stamp == pytest.approx(1_700_000_000.5, abs=1e-9)
    assert scan.sweep_start == scan.stamp
    assert scan.frame_id == "lidar"


def test_stamp_marking_the_sweep_end_moves_the_sweep_start() -> None:
    msg, truth = make_cloud(TS, "velodyne", 100.0, np.random.default_rng(1), width=32)
    scan = decode_pointcloud2(msg, InputConfig(stamp_marks="end"), "test")
    last = truth.time[truth.valid].max()
    assert scan.sweep_start == pytest.approx(100.0 - last, abs=1e-9)
    np.testing.assert_allclose(scan.absolute_times().max(), 100.0, atol=1e-6)


def test_cloud_without_time_field_has_no_time() -> None:
    pts = np.zeros(4, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    pts["x"] = [1, 2, 3, 4]
    msg = make_pointcloud2(TS, header(TS, 5.0, "l"), pts)
    scan = decode_pointcloud2(msg, InputConfig(), "test")
    assert scan.time is None and scan.intensity is None and scan.ring is None
    np.testing.assert_array_equal(scan.points[:, 0], [1, 2, 3, 4])
    end = decode_pointcloud2(
        msg, InputConfig(stamp_marks="end", advanced=InputAdvanced(sweep_period=0.05)), "test"
    )
    assert end.sweep_start == pytest.approx(4.95)


def test_time_field_override_and_absolute_detection() -> None:
    pts = np.zeros(
        3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("stamp_us", "<u4"), ("time", "<f8")]
    )
    pts["x"] = 1
    pts["stamp_us"] = [0, 500, 1000]
    pts["time"] = [1e9 + 0.01, 1e9 + 0.02, 1e9 + 0.03]  # absolute despite the relative name
    msg = make_pointcloud2(TS, header(TS, 1e9, "l"), pts)
    override = InputConfig(time_field=TimeFieldConfig(name="stamp_us", scale=1e-6))
    np.testing.assert_allclose(decode_pointcloud2(msg, override, "t").time, [0, 5e-4, 1e-3])
    np.testing.assert_allclose(
        decode_pointcloud2(msg, InputConfig(), "t").time, [0.01, 0.02, 0.03], atol=1e-6
    )
    missing = InputConfig(time_field=TimeFieldConfig(name="nope", scale=1.0))
    with pytest.raises(SlamError, match="'nope'"):
        decode_pointcloud2(msg, missing, "t")


def test_zero_points_are_dropped_as_no_returns() -> None:
    pts = np.zeros(3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    pts["z"] = [0.0, 1.0, np.inf]
    scan = decode_pointcloud2(make_pointcloud2(TS, header(TS, 1.0, "l"), pts), InputConfig(), "t")
    np.testing.assert_array_equal(scan.source_index, [1])


def test_big_endian_missing_xyz_unknown_datatype_and_short_data_are_named() -> None:
    msg, _ = make_cloud(TS, "ouster", 1.0, np.random.default_rng(0), width=4)
    msg.is_bigendian = True
    with pytest.raises(SlamError, match="big-endian"):
        decode_pointcloud2(msg, InputConfig(), "bag: topic '/p'")
    msg, _ = make_cloud(TS, "ouster", 1.0, np.random.default_rng(0), width=4)
    msg.fields = [f for f in msg.fields if f.name != "y"]
    with pytest.raises(SlamError, match="bag: topic '/p': cloud has no 'y' field"):
        decode_pointcloud2(msg, InputConfig(), "bag: topic '/p'")
    msg, _ = make_cloud(TS, "ouster", 1.0, np.random.default_rng(0), width=4)
    msg.fields[3].datatype = 42
    with pytest.raises(SlamError, match="field 'intensity' has unknown PointField datatype 42"):
        decode_pointcloud2(msg, InputConfig(), "x")
    msg, _ = make_cloud(TS, "ouster", 1.0, np.random.default_rng(0), width=4)
    msg.data = msg.data[:-1]
    with pytest.raises(SlamError, match="layout needs"):
        decode_pointcloud2(msg, InputConfig(), "x")


def test_subset_keeps_every_byte_of_surviving_points() -> None:
    msg, _ = make_cloud(TS, "ouster", 1.0, np.random.default_rng(2), width=8, height=3, row_pad=5)
    idx = np.array([0, 5, 23])
    out = subset_cloud(TS, msg, idx, "x")
    assert (out.height, out.width, out.point_step) == (1, 3, msg.point_step)
    assert [f.name for f in out.fields] == [f.name for f in msg.fields]
    rows = np.asarray(msg.data).reshape(3, -1)[:, : 8 * 48].reshape(24, 48)
    assert bytes(out.data) == rows[idx].tobytes()
    assert out.header is msg.header
    np.testing.assert_array_equal(cloud_array(out, "x")["t"], cloud_array(msg, "x")["t"][idx])


def test_laserscan_to_points() -> None:
    ranges = np.array([1.0, np.nan, 2.0, np.inf, 0.01, 50.0], dtype=np.float32)
    msg = TS.types["sensor_msgs/msg/LaserScan"](
        header=header(TS, 3.0, "laser"),
        angle_min=0.0,
        angle_max=2.5,
        angle_increment=0.5,
        time_increment=0.001,
        scan_time=0.1,
        range_min=0.1,
        range_max=30.0,
        ranges=ranges,
        intensities=np.arange(6, dtype=np.float32),
    )
    scan = decode_laserscan(msg, "t")
    np.testing.assert_array_equal(scan.source_index, [0, 2])
    np.testing.assert_allclose(
        scan.points, [[1, 0, 0], [2 * np.cos(1.0), 2 * np.sin(1.0), 0]], atol=1e-7
    )
    np.testing.assert_allclose(scan.time, [0.0, 0.002])
    np.testing.assert_array_equal(scan.intensity, [0, 2])
    assert stamp_to_sec(msg.header.stamp) == scan.stamp == 3.0


def test_negative_offsets_are_taken_from_the_stamp() -> None:
    """Drivers that stamp the sweep end give per-point times before it (negative)."""
    pts = np.zeros(3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("time", "<f4")])
    pts["x"] = 1
    pts["time"] = [-0.1, -0.05, 0.0]
    msg = make_pointcloud2(TS, header(TS, 50.0, "l"), pts)
    for marks in ("start", "end"):
        scan = decode_pointcloud2(msg, InputConfig(stamp_marks=marks), "t")
        assert scan.sweep_start == pytest.approx(49.9, abs=1e-6)
        np.testing.assert_allclose(scan.time, [0.0, 0.05, 0.1], atol=1e-6)


def test_intensity_field_can_be_chosen() -> None:
    rng = np.random.default_rng(5)
    msg, truth = make_cloud(TS, "ouster", 1_700_000_000.5, rng, width=16, height=4)
    v = truth.valid
    scan = decode_pointcloud2(
        msg, InputConfig(advanced=InputAdvanced(intensity_field="intensity")), "test"
    )
    np.testing.assert_array_equal(scan.intensity, truth.intensity[v] * 0.5 + 1)
    with pytest.raises(SlamError, match="configured intensity field 'gain' is not in the cloud"):
        decode_pointcloud2(msg, InputConfig(advanced=InputAdvanced(intensity_field="gain")), "test")
