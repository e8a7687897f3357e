"""The mounting a run takes: the config's, else the bag's /tf_static, else a simulator's
meta.json, else the default; run.json says which."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.config.input import InputConfig
from slam.io.bag_writer import BagWriter
from slam.io.extrinsics import mounted_input, resolve_extrinsics
from slam.io.records import ImuSample
from slam.io.tf_tree import FrameTransform, TfChainError, TfTree
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate
from tests.slam.conftest import run_slam

OUSTER_IMU = Rotation.from_euler("z", 180, degrees=True)
SHORT = {"lidar": {"columns": 512}, "drive": {"seconds": 1.0, "standstill": 0.2}, "seed": 1}


def _sim(out: Path, **sections) -> Path:
    simulate(SimConfig.model_validate({**SHORT, **sections}), out)
    return out / "run.bag"


@pytest.fixture(scope="module")
def mounted_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s drive with the IMU turned 180° about z, the antenna on a mast, on /tf_static."""
    out = tmp_path_factory.mktemp("mounted")
    return _sim(
        out,
        imu={"rotation": [0, 0, 180]},
        gnss={"lever_arm": [-0.3, 0, 0.6]},
        tf_static=True,
        drive={"seconds": 3.0, "standstill": 0.5},
    )


def test_a_chain_through_a_common_parent_gives_the_pose_of_one_frame_in_the_other() -> None:
    up = (0.0, 0.0, 0.0, 1.0)
    tree = TfTree(
        [
            FrameTransform("/base_link", "os_sensor", up, (0.2, 0.0, 1.0)),
            FrameTransform("base_link", "gnss", tuple(OUSTER_IMU.as_quat()), (-0.1, 0.0, 1.6)),
        ]
    )
    pose, topics = tree.pose("os_sensor", "gnss")
    np.testing.assert_allclose(pose[:3, 3], [-0.3, 0.0, 0.6], atol=1e-12)
    np.testing.assert_allclose(pose[:3, :3], OUSTER_IMU.as_matrix(), atol=1e-12)
    assert topics == {"/tf_static"}
    with pytest.raises(
        TfChainError, match="'os_imu' is in none of them, 'os_sensor' is under 'base_link'"
    ):
        tree.pose("os_sensor", "os_imu")


def test_the_bag_tf_static_gives_the_mounting_the_config_leaves_open(mounted_bag: Path) -> None:
    config = SlamConfig()
    extrinsics = resolve_extrinsics(config, [mounted_bag])
    report = extrinsics.report()
    assert {report[k]["source"] for k in ("imu_rotation", "imu_translation", "lever_arm")} == {
        "tf_static"
    }
    rotation = Rotation.from_quat(config.input.imu_rotation)
    assert (rotation.inv() * OUSTER_IMU).magnitude() < 1e-9
    assert config.gnss.lever_arm == pytest.approx((-0.3, 0.0, 0.6))
    assert report["frames"] == {"lidar": "os_sensor", "imu": "os_imu", "gnss": "gnss"}
    assert extrinsics.warnings == []


def test_the_config_wins_and_a_contradiction_is_one_warning(mounted_bag: Path) -> None:
    config = SlamConfig.model_validate({"input": {"imu_rotation": [0, 0, 0, 1]}})
    extrinsics = resolve_extrinsics(config, [mounted_bag])
    assert extrinsics.imu_rotation.source == "config"
    assert config.input.imu_rotation == (0.0, 0.0, 0.0, 1.0)
    assert extrinsics.lever_arm.source == "tf_static"
    assert len(extrinsics.warnings) == 1
    assert "input.imu_rotation" in extrinsics.warnings[0] and "180.0°" in extrinsics.warnings[0]


def test_a_bag_without_tf_takes_meta_json_else_the_default(tmp_path: Path) -> None:
    bag = _sim(tmp_path / "sim", gnss={"lever_arm": [-0.3, 0, 0.6]})
    config = SlamConfig()
    extrinsics = resolve_extrinsics(config, [bag])
    assert extrinsics.lever_arm.source == "meta.json" and config.gnss.lever_arm == (-0.3, 0, 0.6)
    assert extrinsics.imu_rotation.source == "meta.json"
    alone = tmp_path / "real" / "run.bag"
    alone.parent.mkdir()
    shutil.copy(bag, alone)
    config = SlamConfig()
    extrinsics = resolve_extrinsics(config, [alone])
    assert {e.source for e in (extrinsics.imu_rotation, extrinsics.lever_arm)} == {"default"}
    assert config.input.imu_rotation == (0.0, 0.0, 0.0, 1.0)
    assert config.gnss.lever_arm == (0.0, 0.0, 0.0) and extrinsics.warnings == []


def test_transforms_that_do_not_join_the_frames_fall_back_with_a_warning(tmp_path: Path) -> None:
    bag = tmp_path / "broken.bag"
    points = np.zeros(4, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    with BagWriter(bag) as writer:
        up = (0.0, 0.0, 0.0, 1.0)
        writer.write_tf_static(1.0, [FrameTransform("base_link", "os_sensor", up, (0, 0, 1))])
        imu = ImuSample(1.0, np.zeros(3), np.array([0, 0, 9.8]), None, frame_id="os_imu")
        writer.write_imu("/imu", imu)
        writer.write_cloud("/points", 1.0, "os_sensor", points)
    config = SlamConfig()
    extrinsics = resolve_extrinsics(config, [bag])
    assert extrinsics.imu_rotation.source == "default"
    assert len(extrinsics.warnings) == 1
    assert "no chain of transforms from 'os_imu' to 'os_sensor'" in extrinsics.warnings[0]
    assert "input.imu_rotation" in extrinsics.warnings[0]


def test_a_rotated_imu_maps_from_tf_static_alone(mounted_bag: Path, tmp_path: Path) -> None:
    """IMU factors with the rotation from /tf_static: the accelerometer bias they find is the
    simulated one (0.02 m/s^2 sigma); an IMU taken as aligned would need ~0.5 m/s^2 to explain
    the vehicle's acceleration read backwards."""
    config = tmp_path / "imu.yaml"
    config.write_text("imu: {enabled: true}\n")
    out = tmp_path / "run"
    report = run_slam([str(mounted_bag), "--out", str(out), "--config", str(config)])
    rotation = report["extrinsics"]["imu_rotation"]
    assert rotation["source"] == "tf_static"
    assert (Rotation.from_quat(rotation["value"]).inv() * OUSTER_IMU).magnitude() < 1e-6
    assert report["imu"]["factors"] >= 2
    assert np.linalg.norm(report["imu"]["final_bias"]["accelerometer"]) < 0.1


def test_the_filter_commands_level_with_the_bags_imu_rotation(mounted_bag: Path) -> None:
    """`slam filter` and `slam score-filter` read no SlamConfig, but their gravity must still
    turn the IMU's readings by the mounting on /tf_static."""
    resolved = mounted_input(InputConfig(), [mounted_bag])
    turn = Rotation.from_quat(resolved.imu_rotation) * OUSTER_IMU.inv()
    assert turn.magnitude() < 1e-6
    kept = mounted_input(InputConfig(imu_rotation=(0.0, 0.0, 0.0, 1.0)), [mounted_bag])
    assert kept.imu_rotation == (0.0, 0.0, 0.0, 1.0)  # a configured rotation wins
