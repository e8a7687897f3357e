"""The simulator's real mountings: an IMU rotated in the housing and stamped late, and the
mounting published on /tf_static as the drivers publish it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from scipy.spatial.transform import Rotation

from slam.config.input import InputConfig
from slam.io import ImuSample, open_source
from slam.io.bag_tf import read_bag_mounting
from slam.sim.imu import Imu
from slam.sim.scene import Scene
from slam.sim.simulation import bag_name, simulate
from slam.sim.trajectory import Trajectory
from tests.slam.sim.conftest import small_config

MOUNTED = {
    "imu": {"rotation": [10.0, -20.0, 180.0], "time_offset": 0.015},
    "gnss": {"lever_arm": [-0.3, 0.0, 0.6]},
    "tf_static": True,
    "drive": {"seconds": 1.0, "standstill": 0.2},
}


def test_a_rotated_imu_reads_the_same_motion_in_its_own_frame() -> None:
    aligned = small_config(drive={"seconds": 6.0, "standstill": 0.5})
    mounted = small_config(drive={"seconds": 6.0, "standstill": 0.5}, imu=MOUNTED["imu"])
    trajectory = Trajectory(aligned, Scene(aligned))
    times = np.linspace(0.0, 6.0, 200)
    rng = np.random.default_rng(0)
    gyro, force = Imu(aligned.imu, rng).true_measurements(trajectory, times)
    gyro_m, force_m = Imu(mounted.imu, rng).true_measurements(trajectory, times)
    to_lidar = Rotation.from_euler("xyz", [10.0, -20.0, 180.0], degrees=True)
    assert np.abs(gyro_m - gyro).max() > 0.01  # the readings do change
    np.testing.assert_allclose(to_lidar.apply(gyro_m), gyro, atol=1e-12)
    np.testing.assert_allclose(to_lidar.apply(force_m), force, atol=1e-12)


def _imu(out: Path) -> list[ImuSample]:
    with open_source([out / "run.bag"]) as source:
        return [r for r in source.records(("imu",))]


def test_the_time_offset_stamps_each_sample_late(tmp_path: Path) -> None:
    plain = small_config(drive=MOUNTED["drive"])
    late = small_config(drive=MOUNTED["drive"], imu={"time_offset": 0.015})
    simulate(plain, tmp_path / "plain")
    simulate(late, tmp_path / "late")
    a, b = _imu(tmp_path / "plain"), _imu(tmp_path / "late")
    assert len(a) == len(b) > 100
    np.testing.assert_allclose([s.stamp for s in b], [s.stamp + 0.015 for s in a], atol=1e-6)
    np.testing.assert_array_equal(
        [s.linear_acceleration for s in b], [s.linear_acceleration for s in a]
    )


@pytest.mark.parametrize("fmt", ["ros1", "ros2-mcap"])
def test_the_mounting_is_on_tf_static_once_before_any_sensor(tmp_path: Path, fmt: str) -> None:
    config = small_config(format=fmt, **MOUNTED)
    result = simulate(config, tmp_path)
    bag = tmp_path / bag_name(config)
    with AnyReader([bag]) as reader:
        first = next(reader.messages())[0]
        tf = [c for c in reader.connections if c.topic == "/tf_static"]
    assert first.topic == "/tf_static" and sum(c.msgcount for c in tf) == 1
    assert result.imu > 0
    tree = read_bag_mounting([bag], InputConfig()).tree
    imu_pose, _ = tree.pose("os_sensor", "os_imu")
    to_lidar = Rotation.from_euler("xyz", [10.0, -20.0, 180.0], degrees=True)
    np.testing.assert_allclose(imu_pose[:3, :3], to_lidar.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(imu_pose[:3, 3], config.imu.offset, atol=1e-9)
    antenna, _ = tree.pose("os_sensor", "gnss")  # chained through base_link
    np.testing.assert_allclose(antenna[:3, 3], [-0.3, 0.0, 0.6], atol=1e-9)
    meta = json.loads((tmp_path / "meta.json").read_text())
    np.testing.assert_allclose(
        Rotation.from_quat(meta["imu_rotation"]).as_matrix(), to_lidar.as_matrix(), atol=1e-9
    )
    assert meta["imu_time_offset"] == 0.015 and len(meta["tf_static"]) == 4
