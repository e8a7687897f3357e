"""map.ply written tile by tile holds the voxels a downsampling of the whole cloud gives, and a
run whose submaps wait on disk writes the same map as one that keeps them in memory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.geometry.voxel_grid import voxel_downsample_stamped
from slam.graph.submap_spill import SpilledSubmap, spill_submap
from slam.graph.submaps import Submap
from slam.io.records import Scan
from slam.mapper import Mapper
from slam.outputs.map_stream import TILE, write_map_stream
from slam.outputs.ply import read_map_ply_chunks
from tests.slam.odometry.test_gaussian_map import box_scene
from tests.slam.test_mapper_stream import ListSource

RNG = np.random.default_rng(5)


def submaps_over_tiles(count: int) -> tuple[list[Submap], np.ndarray, np.ndarray]:
    """Overlapping submaps spread over several tiles (a voxel then often straddles two), with
    intensity and a node per point; their anchor poses, and the nodes' stamps."""
    submaps, poses = [], []
    for k in range(count):
        points = RNG.uniform([-8, -8, -1], [8, 8, 2], (20_000, 3))
        points[: len(points) // 2, :2] = np.round(points[: len(points) // 2, :2], 1)  # on edges
        intensity = RNG.integers(0, 3000, len(points)).astype(np.float64)
        node = np.full(len(points), 3 * k) + RNG.integers(0, 3, len(points))
        submaps.append(Submap(3 * k, 3 * k + 2, points, intensity, node))
        for _ in range(3):
            pose = np.eye(4)
            pose[:3, :3] = Rotation.from_euler("z", RNG.uniform(-0.5, 0.5)).as_matrix()
            pose[:3, 3] = [4.0 * k + RNG.uniform(-1, 1), 0.5 * k, 0.0]
            poses.append(pose)
    return submaps, np.stack(poses), 100.0 + 0.1 * np.arange(len(poses))


def read_all(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    (points, intensity, time), *rest = read_map_ply_chunks(path, 10**9)
    assert not rest
    return points, intensity, time


def matched(got: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """For each expected point, the index of the got point at it (each used once), to float32
    rounding."""
    distance, index = cKDTree(got).query(expected)
    assert distance.max() < 1e-5  # float32 at 30 m
    assert len(np.unique(index)) == len(index) == len(got)
    return index


def test_tiles_give_the_voxels_of_the_whole_cloud(tmp_path: Path) -> None:
    submaps, poses, stamps = submaps_over_tiles(6)
    extent = write_map_stream(tmp_path / "map.ply", submaps, poses, stamps, 0.1, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["map.ply"]  # the tiles' folder is gone
    placed = np.concatenate([s.in_frame(poses[s.anchor]) for s in submaps])
    assert np.ptp(placed[:, 0]) > 3 * TILE  # the map spans several tiles
    whole = voxel_downsample_stamped(
        placed.astype(np.float32),  # the precision the tiles keep, as map.ply does
        0.1,
        np.concatenate([s.intensity for s in submaps]),
        stamps[np.concatenate([s.node for s in submaps])],
    )
    points, intensity, time = read_all(tmp_path / "map.ply")
    assert extent.count == len(points) == len(whole[0])
    index = matched(points, whole[0])
    np.testing.assert_allclose(intensity[index], whole[1], rtol=1e-6)
    np.testing.assert_array_equal(time[index], whole[2])
    np.testing.assert_allclose(extent.lower, whole[0].min(axis=0), atol=1e-5)
    np.testing.assert_allclose(extent.upper, whole[0].max(axis=0), atol=1e-5)


def test_a_map_without_submaps_is_an_empty_ply(tmp_path: Path) -> None:
    extent = write_map_stream(
        tmp_path / "map.ply", [], np.zeros((0, 4, 4)), np.zeros(0), 0.1, tmp_path
    )
    assert extent.count == 0
    assert list(read_map_ply_chunks(tmp_path / "map.ply", 10)) == []


def test_spilled_submaps_give_the_map_of_submaps_in_memory(tmp_path: Path) -> None:
    """A drive along the box (0.1 m a scan, a submap every 0.3 m) mapped with its closed
    submaps in memory and with them on disk: the same submaps; and the in-memory run's submaps
    written to disk give its map.ply byte for byte (KISS-ICP's threads make two runs differ in
    the last bits, so the map is compared on one run's submaps)."""
    world = box_scene()
    shade = RNG.uniform(0, 1000, len(world))
    scans = [Scan(100.0 + 0.1 * i, world - [0.1 * i, 0.0, 0.0], intensity=shade) for i in range(16)]
    config = SlamConfig()
    config.gnss.enabled = False
    config.submaps.advanced.distance = 0.3
    memory = Mapper(config).run(ListSource(scans))
    spilled = Mapper(config).run(ListSource(scans), spill=tmp_path / "run")
    assert len(memory.submaps) == len(spilled.submaps) >= 4
    assert all(isinstance(s, SpilledSubmap) for s in spilled.submaps)
    assert len(list((tmp_path / "run").iterdir())) == len(spilled.submaps)
    np.testing.assert_allclose(memory.poses, spilled.poses, atol=1e-6)
    for a, b in zip(memory.submaps, spilled.submaps, strict=True):
        assert (a.anchor, a.last) == (b.anchor, b.last)
        assert len(a.points) == len(b.points) == len(a.intensity) == len(b.node)
    on_disk = [spill_submap(s, tmp_path / "copy") for s in memory.submaps]
    maps = []
    for name, submaps in (("memory", memory.submaps), ("disk", on_disk)):
        path = tmp_path / f"{name}.ply"
        write_map_stream(path, submaps, memory.poses, memory.stamps, 0.1, tmp_path)
        maps.append(path.read_bytes())
    assert maps[0] == maps[1] and len(maps[0]) > 10_000
