"""Submaps group scans by distance and hold points rigidly in their anchor's frame; the map is
levelled by gravity and turned onto ENU by the first metres of fixes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config.graph import SubmapAdvanced
from slam.geometry.voxel_hash import first_in_voxel
from slam.gnss.fixes import GnssMeasurement
from slam.graph.placement import enu_alignment, level_transform
from slam.graph.submaps import SubmapBuilder


def pose(x: float, yaw: float = 0.0) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    out[:3, 3] = (x, 0.5 * x, 0.0)
    return out


def test_submaps_split_by_distance_and_keep_world_geometry() -> None:
    rng = np.random.default_rng(1)
    world = rng.uniform(-20, 40, (3000, 3))  # a static scene
    builder = SubmapBuilder(SubmapAdvanced(distance=5.0, voxel_size=0.01))
    poses = [pose(0.5 * i, 0.01 * i) for i in range(40)]  # 0.56 m per scan, 22 m in all
    for i, p in enumerate(poses):
        local = (world - p[:3, 3]) @ p[:3, :3]  # the scene seen from pose i
        builder.add(i, p, local, np.full(len(local), float(i)))
    submaps = builder.finish()
    assert len(submaps) == 5  # 22 m / 5 m
    assert [s.anchor for s in submaps] == [0, 9, 18, 27, 36]
    assert submaps[-1].last == 39 and submaps[0].last == 8
    for s in submaps:
        placed = s.in_frame(poses[s.anchor])
        # every stored point is a scene point (to the voxel's first-seen point)
        nearest = np.min(np.linalg.norm(placed[:200, None, :] - world[None], axis=2), axis=1)
        assert nearest.max() < 1e-9
        assert s.intensity is not None and s.intensity.min() >= s.anchor


def test_a_submap_holds_the_first_point_of_each_of_its_voxels_with_its_own_intensity() -> None:
    rng = np.random.default_rng(4)
    world = rng.uniform(-10, 10, (4000, 3))
    voxel = 0.5
    builder = SubmapBuilder(SubmapAdvanced(distance=100.0, voxel_size=voxel, remove_moving=False))
    poses = [pose(0.3 * i, 0.02 * i) for i in range(6)]
    moved, ids = [], []
    for i, p in enumerate(poses):
        local = (world - p[:3, 3]) @ p[:3, :3]
        point_id = np.arange(len(world), dtype=np.float64) + 10_000 * i  # each point its own id
        builder.add(i, p, local, point_id)
        keep = first_in_voxel(local, voxel)  # the sensor-frame thinning, then the anchor frame
        relative = np.linalg.solve(poses[0], p)
        moved.append(local[keep] @ relative[:3, :3].T + relative[:3, 3])
        ids.append(point_id[keep])
    (submap,) = builder.finish()
    whole = np.concatenate(moved)
    first = first_in_voxel(whole, voxel)  # one pass over every scan: the reference
    assert np.array_equal(submap.points, whole[first])
    assert np.array_equal(submap.intensity, np.concatenate(ids)[first])


def test_level_transform_puts_gravity_down() -> None:
    tilt = Rotation.from_euler("xy", [4.0, -7.0], degrees=True)
    gravity = tilt.inv().apply([0.0, 0.0, -1.0])  # measured in the tilted sensor frame
    level = level_transform(gravity)
    np.testing.assert_allclose(level[:3, :3] @ gravity, [0, 0, -1], atol=1e-12)
    np.testing.assert_array_equal(level_transform(None), np.eye(4))


def test_enu_alignment_from_the_first_metres_of_fixes() -> None:
    poses = np.stack([pose(0.2 * i) for i in range(100)])
    lever = np.array([-0.25, 0.0, 0.35])
    yaw, shift = np.radians(37.0), np.array([100.0, -50.0, 2.0])
    turn = Rotation.from_euler("z", yaw)
    measurements = []
    for i in range(0, 99, 2):
        antenna = poses[i, :3, :3] @ lever + poses[i, :3, 3]
        enu = turn.apply(antenna) + shift
        measurements.append(GnssMeasurement(0.0, enu, np.eye(3) * 1e-4, i, 0.0))
    t = enu_alignment(poses, lever, measurements, distance=5.0)
    assert t is not None
    assert np.degrees(Rotation.from_matrix(t[:3, :3]).as_euler("zyx")[0]) == pytest.approx(
        37.0, abs=1e-6
    )
    np.testing.assert_allclose(t[:3, 3], shift, atol=1e-6)
    standing = [GnssMeasurement(0.0, np.zeros(3), np.eye(3), i, 0.0) for i in range(5)]
    assert enu_alignment(poses, lever, standing, 5.0) is None  # no heading while standing


def test_enu_alignment_waits_out_a_standstill_with_jitter() -> None:
    """120 s standing with 2 cm of RTK jitter (metres of summed path), then driving off at 60
    degrees: the heading comes from the drive; standing alone gives none."""
    rng = np.random.default_rng(7)
    standing, driving = 600, 50  # fixes at 5 Hz; the drive at 1 m/s
    x = np.r_[np.zeros(standing), 0.2 * np.arange(1, driving + 1)]
    poses = np.zeros((x.size, 4, 4))
    poses[:] = np.eye(4)
    poses[:, 0, 3] = x
    turn = Rotation.from_euler("z", 60.0, degrees=True)
    enu = turn.apply(poses[:, :3, 3]) + rng.normal(0.0, 0.02, (x.size, 3))
    fixes = [GnssMeasurement(0.0, e, np.eye(3) * 4e-4, i, 0.0) for i, e in enumerate(enu)]
    t = enu_alignment(poses, np.zeros(3), fixes, distance=10.0)
    assert t is not None
    yaw = np.degrees(Rotation.from_matrix(t[:3, :3]).as_euler("zyx")[0])
    assert yaw == pytest.approx(60.0, abs=0.5)
    assert enu_alignment(poses, np.zeros(3), fixes[:standing], 10.0) is None
