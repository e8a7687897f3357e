"""The map outputs: voxel centroids, map.ply through our reader and Open3D's, map.json, the picture."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np
import open3d as o3d
import pytest

from slam.errors import SlamError
from slam.geometry.voxel_grid import voxel_downsample, voxel_downsample_stamped
from slam.outputs.map_json import write_map_json
from slam.outputs.ply import read_map_ply, read_map_ply_chunks, write_map_ply
from slam.outputs.topdown import render_topdown


def lattice_cloud(rng: np.random.Generator, offset: float = 0.0):
    """Points in known unit voxels: every voxel gets 1-5 points strictly inside it, and one point on
    the lattice origin pins the grid (voxels are counted from the cloud's minimum)."""
    cells = rng.choice(6**3, size=60, replace=False)
    ijk = np.stack(np.unravel_index(cells, (6, 6, 6)), axis=1).astype(float)
    ijk = np.vstack([[0.0, 0.0, 0.0], ijk[np.any(ijk != 0, axis=1)]])
    per = rng.integers(1, 6, len(ijk))
    owner = np.repeat(np.arange(len(ijk)), per)
    points = ijk[owner] + rng.uniform(0.05, 0.9, (owner.size, 3))
    points[0] = 0.0
    intensity = rng.uniform(0, 100, owner.size)
    expected = np.array([points[owner == k].mean(axis=0) for k in range(len(ijk))])
    expected_i = np.array([intensity[owner == k].mean() for k in range(len(ijk))])
    return points + offset, intensity, expected + offset, expected_i


def by_rows(points: np.ndarray, *columns: np.ndarray) -> list[np.ndarray]:
    order = np.lexsort(np.floor(points).T[::-1])
    return [points[order], *(c[order] for c in columns)]


@pytest.mark.parametrize("offset", [0.0, 5.0e6])
def test_voxel_centroids_and_mean_intensity(offset: float) -> None:
    points, intensity, expected, expected_i = lattice_cloud(np.random.default_rng(3), offset)
    centroids, mean = voxel_downsample(points, 1.0, intensity)
    assert centroids.shape == expected.shape and mean.shape == expected_i.shape
    got, got_i = by_rows(centroids, mean)
    want, want_i = by_rows(expected, expected_i)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got_i, want_i, rtol=1e-12)


def test_voxel_counts_and_empty() -> None:
    rng = np.random.default_rng(4)
    dense = rng.uniform(0, 1, (10_000, 3)) * 0.999  # inside one 1 m voxel...
    centroids, none = voxel_downsample(dense, 1.0)
    assert centroids.shape == (1, 3) and none is None
    assert len(voxel_downsample(dense, 0.25)[0]) == 64  # ...and 4^3 quarter-metre ones
    empty, empty_i = voxel_downsample(np.zeros((0, 3)), 0.1, np.zeros(0))
    assert empty.shape == (0, 3) and empty_i.shape == (0,)
    with pytest.raises(ValueError):
        voxel_downsample(dense, 0.0)


def test_ply_round_trip_through_our_reader_and_open3d(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    points = rng.uniform(-800, 800, (2000, 3))
    intensity = rng.uniform(0, 4000, 2000)
    path = tmp_path / "map.ply"
    write_map_ply(path, points, intensity)
    assert [p.name for p in tmp_path.iterdir()] == ["map.ply"]  # no staging left behind

    read, read_i = read_map_ply(path)
    np.testing.assert_array_equal(read, points.astype(np.float32))
    np.testing.assert_array_equal(read_i, intensity.astype(np.float32))

    cloud = o3d.t.io.read_point_cloud(str(path))
    np.testing.assert_array_equal(cloud.point.positions.numpy(), points.astype(np.float32))
    assert "intensity" in cloud.point
    np.testing.assert_array_equal(cloud.point.intensity.numpy().ravel(), read_i)
    legacy = o3d.io.read_point_cloud(str(path))
    np.testing.assert_array_equal(np.asarray(legacy.points), read)


def test_ply_records_are_those_of_open3ds_tensor_writer(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    points, intensity = rng.uniform(-800, 800, (500, 3)), rng.uniform(0, 4000, 500)
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(points.astype(np.float32)))
    cloud.point.intensity = o3d.core.Tensor(intensity.astype(np.float32)[:, None])
    assert o3d.t.io.write_point_cloud(str(tmp_path / "open3d.ply"), cloud)
    write_map_ply(tmp_path / "ours.ply", points, intensity)
    ours, theirs = ((tmp_path / name).read_bytes() for name in ("ours.ply", "open3d.ply"))
    records = [data[data.index(b"end_header\n") :] for data in (ours, theirs)]
    assert records[0] == records[1]
    for read, expected in zip(
        read_map_ply(tmp_path / "open3d.ply"), read_map_ply(tmp_path / "ours.ply"), strict=True
    ):
        np.testing.assert_array_equal(read, expected)


def test_ply_without_intensity_and_with_no_points(tmp_path: Path) -> None:
    write_map_ply(tmp_path / "a.ply", np.ones((3, 3)), None)
    points, intensity = read_map_ply(tmp_path / "a.ply")
    assert points.shape == (3, 3) and intensity is None
    write_map_ply(tmp_path / "empty.ply", np.zeros((0, 3)), np.zeros(0))
    points, intensity = read_map_ply(tmp_path / "empty.ply")
    assert points.shape == (0, 3) and intensity.shape == (0,)
    assert o3d.t.io.read_point_cloud(str(tmp_path / "empty.ply")).point.positions.shape[0] == 0


def test_ply_reader_rejects_other_files_by_name(tmp_path: Path) -> None:
    ascii_ply = tmp_path / "ascii.ply"
    ascii_ply.write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"
    )
    other = tmp_path / "notes.ply"
    other.write_bytes(b"\x00\x01binary junk without a header")
    truncated = tmp_path / "short.ply"
    write_map_ply(truncated, np.ones((10, 3)), None)
    truncated.write_bytes(truncated.read_bytes()[:-4])
    for path, words in [(ascii_ply, "ascii"), (other, "not a PLY"), (truncated, "truncated")]:
        with pytest.raises(SlamError, match=words) as error:
            read_map_ply(path)
        assert str(path) in str(error.value)


def test_map_json(tmp_path: Path) -> None:
    points = np.array([[-1.0, 2.0, 0.5], [3.0, -4.0, 1.5]])
    path = tmp_path / "map.json"
    write_map_json(
        path,
        frame="enu",
        origin=(48.1, 11.5, 520.0),
        voxel_size=0.05,
        points=points,
        extra={"scans": 12},
    )
    content = json.loads(path.read_text())
    assert content == {
        "frame": "enu",
        "origin": {"latitude": 48.1, "longitude": 11.5, "altitude": 520.0},
        "voxel_size": 0.05,
        "points": 2,
        "bounds": {"min": [-1.0, -4.0, 0.5], "max": [3.0, 2.0, 1.5]},
        "units": "m",
        "ply": "map.ply",
        "scans": 12,
    }
    write_map_json(path, frame="odom", origin=None, voxel_size=0.1, points=np.zeros((0, 3)))
    content = json.loads(path.read_text())
    assert content["origin"] is None and content["points"] == 0 and content["bounds"] is None


def park_map(scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dim ground with one bright row of poles along y = 5, a far stray return, and a drive."""
    rng = np.random.default_rng(6)
    ground = np.c_[rng.uniform(0, 60, (200_000, 2)), rng.normal(0, 0.02, 200_000)]
    poles = np.c_[rng.uniform(0, 60, 20_000), rng.normal(5, 0.03, 20_000), np.ones(20_000)]
    points = np.vstack([ground, poles, [[4000.0, -3000.0, 0.0]]])
    intensity = np.r_[rng.uniform(0.05, 0.2, 200_000), np.full(20_000, 0.9), 1.0] * scale
    t = np.linspace(0, 1, 300)
    return points, intensity, np.c_[5 + 50 * t, 20 + 2 * np.sin(6 * t)]


def pixels(path: Path) -> np.ndarray:
    image = matplotlib.image.imread(path)
    return image[..., :3]


def test_topdown_picture_shows_the_map_and_the_track(tmp_path: Path) -> None:
    points, intensity, track = park_map(1.0)
    path = tmp_path / "map_topdown.png"
    render_topdown(
        path,
        lambda: [(points, intensity)],
        track,
        title="map",
        extra_tracks={"reference": track + [0, 3], "odometry": track - [0, 3]},
    )
    assert [p.name for p in tmp_path.iterdir()] == ["map_topdown.png"]
    image = pixels(path)
    height, width = image.shape[:2]
    assert 600 < width < 1500 and 0.8 < height / width < 1.25  # square: the stray was cropped
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    grey = (np.abs(r - g) < 0.02) & (np.abs(g - b) < 0.02)
    bright_rows = np.flatnonzero(np.mean(grey & (r > 0.9), axis=1) > 0.5)
    assert bright_rows.size > 0  # the row of poles is one white line across the picture
    dim = grey & (r > 0.05) & (r < 0.9)  # equalized: the ground spans the greys below the poles
    assert dim.mean() > 0.2  # the ground is grey, not black
    assert np.any((g > 0.9) & (r < 0.1) & (b < 0.1)), "no green start marker"
    assert np.any((r > 0.9) & (g < 0.1) & (b < 0.1)), "no red end marker"
    assert np.any((r > 0.9) & (g > 0.5) & (g < 0.8) & (b < 0.1)), "no orange trajectory"
    assert np.any((r < 0.1) & (g > 0.9) & (b > 0.9)), "no cyan reference"


def test_topdown_grey_scale_follows_the_data(tmp_path: Path) -> None:
    """KITTI reflectance (0-1) and Ouster intensity (thousands) give the same picture."""
    for name, scale in (("kitti.png", 1.0), ("ouster.png", 3000.0)):
        points, intensity, track = park_map(scale)
        render_topdown(
            tmp_path / name, lambda chunk=(points, intensity): [chunk], track, title="map"
        )
    kitti, ouster = pixels(tmp_path / "kitti.png"), pixels(tmp_path / "ouster.png")
    assert kitti.shape == ouster.shape
    differ = np.any(np.abs(kitti - ouster) > 2 / 255, axis=-1)  # rank ties may round apart
    assert differ.mean() < 1e-3
    assert kitti.std() > 0.1


def test_topdown_without_intensity_shows_height(tmp_path: Path) -> None:
    points, _, track = park_map(1.0)
    render_topdown(tmp_path / "h.png", lambda: [(points, None)], track, title="height", cell=0.2)
    image = pixels(tmp_path / "h.png")
    assert np.any(np.mean(image[..., 0] > 0.9, axis=1) > 0.5)  # the 1 m high poles are white


def test_ply_time_round_trips_in_chunks_and_open3d_still_reads_the_map(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    points, intensity = rng.uniform(-50, 50, (1000, 3)), rng.uniform(0, 255, 1000)
    stamps = 1.7e9 + np.sort(rng.uniform(0, 600, 1000))
    write_map_ply(tmp_path / "map.ply", points, intensity, stamps)
    chunks = list(read_map_ply_chunks(tmp_path / "map.ply", 300))
    assert [len(c[0]) for c in chunks] == [300, 300, 300, 100]
    np.testing.assert_array_equal(np.concatenate([c[2] for c in chunks]), stamps)  # float64
    read, read_i = read_map_ply(tmp_path / "map.ply")
    np.testing.assert_array_equal(read, points.astype(np.float32))
    cloud = o3d.t.io.read_point_cloud(str(tmp_path / "map.ply"))
    np.testing.assert_array_equal(cloud.point.positions.numpy(), points.astype(np.float32))


def test_each_voxel_keeps_the_earliest_stamp_of_its_points() -> None:
    points = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.5, 0.5, 0.5]])
    centroids, _, earliest = voxel_downsample_stamped(points, 0.1, None, np.array([5.0, 3.0, 9.0]))
    order = np.argsort(centroids[:, 0])
    np.testing.assert_array_equal(earliest[order], [3.0, 9.0])
