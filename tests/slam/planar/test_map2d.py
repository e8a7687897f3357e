"""`slam map2d` on a simulated LaserScan + odometry bag (the Scout Mini study's setup)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from slam.cli import app
from slam.geometry.trajectory import Trajectory
from slam.io.bag_source import BagSource
from slam.io.trajectory_files import write_tum
from slam.outputs.ply import read_map_ply
from slam.planar.laser_input import bag_laser_scans
from slam.planar.map2d import Map2dConfig, build_map2d
from slam.planar.occupancy import FREE, OCCUPIED, UNKNOWN, read_pgm
from slam.planar.scan_map import project_scans
from slam.planar.track import PlanarTrack
from slam.sim.planar.floor_plan import PlanarScanner, distance_to_plan
from slam.sim.planar.laser_bag import LaserDrive, simulate_laser_bag
from slam.sim.planar.scenes import office


@pytest.fixture(scope="module")
def mapped(office_bag, tmp_path_factory) -> tuple[Path, dict]:
    bag, _, _ = office_bag
    out = tmp_path_factory.mktemp("map2d_out") / "map"
    result = CliRunner().invoke(app, ["map2d", str(bag), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, json.loads((out / "map2d.json").read_text())


def test_every_beam_is_accounted_for(office_bag, mapped) -> None:
    _, _, sim = office_bag
    _, report = mapped
    c = report["counts"]
    rays = len(sim["scanner"].angles)
    assert c["scans"] == sim["made"]["scans"] and c["beams"] == c["scans"] * rays
    dropped = c["nan"] + c["inf"] + c["below_range_min"] + c["above_range_max"]
    assert c["valid"] + dropped == c["beams"]
    assert dropped >= sim["made"]["invalid"] and c["above_range_max"] > 0 and c["nan"] > 0
    assert c["outside_odometry"] == 0 and c["map_points"] == c["valid"]


def test_map_lies_on_the_walls_and_dbscan_takes_the_spurious_returns(office_bag, mapped) -> None:
    _, plan, sim = office_bag
    out, report = mapped
    kept, _ = read_map_ply(out / "map2d_points.ply")
    off = distance_to_plan(kept, plan)
    assert np.mean(off < 0.03) > 0.995  # returns 1 cm noisy, placed from the odometry
    assert report["counts"]["map_points"] - len(kept) == report["counts"]["noise"]
    full = build_map2d([office_bag[0]], Map2dConfig())
    off = distance_to_plan(full.scan_map.points, plan)
    isolated = off > 0.35  # spurious returns beyond DBSCAN's eps from any structure
    assert isolated.sum() > 0.3 * sim["made"]["spurious"]
    assert full.noise[isolated].mean() > 0.95  # nearly all of them dropped
    assert full.noise[off < 0.03].mean() < 1e-4  # and next to nothing of the walls
    s = report["scores"]
    assert s["clusters"] >= 1 and s["noise"] >= 0
    assert set(s) >= {"silhouette", "calinski_harabasz", "davies_bouldin"}


def test_occupancy_grid_loads_as_map_server_reads_it(office_bag, mapped) -> None:
    _, plan, sim = office_bag
    out, report = mapped
    meta = yaml.safe_load((out / "map2d.yaml").read_text())
    assert meta["image"] == "map2d.pgm" and meta["mode"] == "trinary" and meta["negate"] == 0
    image = read_pgm(out / meta["image"])
    assert list(image.shape[::-1]) == report["occupancy"]["cells"]
    res, (x0, y0, _) = meta["resolution"], meta["origin"]

    def pixel(x: float, y: float) -> int:
        col, row = int((x - x0) / res), int((y - y0) / res)
        return int(image[image.shape[0] - 1 - row, col])  # row 0 of the image is the top

    track = sim["track"]
    on_path = [pixel(x, y) for x, y in zip(track.x[::50], track.y[::50], strict=True)]
    assert all(v == FREE for v in on_path)
    walls = [pixel(*p) for p in [(2.0, 0.0 + 0.01), (8.0 - 0.01, 2.5), (4.0 + 0.01, 1.0)]]
    assert walls == [OCCUPIED] * 3
    assert pixel(x0 + res / 2, y0 + res / 2) == UNKNOWN  # outside the building
    assert set(np.unique(image)) <= {FREE, OCCUPIED, UNKNOWN}
    assert (out / "occupancy.png").exists()
    assert_office_walls_drawn(out / "map2d.png")
    assert yaml.safe_load((out / "config.yaml").read_text())["dbscan"]["eps"] == 0.3


def assert_office_walls_drawn(png: Path) -> None:
    """The picture shows the office: inside the axes' frame (the rows and columns dark over most
    of their length), the returns darken three vertical lines, the walls at x = 0, 4 and 8 m,
    evenly spaced, and the odometry is drawn in blue."""
    image = mpimg.imread(png)[..., :3]
    dark = (np.ptp(image, axis=2) < 0.05) & (image[..., 0] < 0.5)
    rows = np.flatnonzero(dark.mean(axis=1) > 0.5)
    cols = np.flatnonzero(dark.mean(axis=0) > 0.5)
    inside = dark[rows.min() + 3 : rows.max() - 2, cols.min() + 3 : cols.max() - 2]
    vertical = inside.mean(axis=0) > 0.4  # walls over most of the building's height
    walls = np.flatnonzero(np.diff(np.r_[0, vertical.astype(int)]) == 1)
    assert len(walls) == 3, walls
    assert walls[1] - walls[0] == pytest.approx(walls[2] - walls[1], rel=0.03)
    blue = (image[..., 2] > 0.55) & (image[..., 0] < 0.3)
    assert blue.sum() > 500  # the track, not only the legend's sample


def test_each_beam_is_placed_from_the_pose_at_its_own_time(tmp_path: Path) -> None:
    """Spinning at 3 rad/s, a 0.1 s sweep turns 17°: beam times must be used."""
    plan = office()
    scanner = PlanarScanner(increment=np.deg2rad(1.0), noise=0.002, range_max=10)
    drive = LaserDrive(np.array([[1, 1], [3, 1.5]]), speed=0.5, spin_rate=3.0)
    track, _ = simulate_laser_bag(tmp_path / "spin.bag", plan, drive, scanner, seed=1, spurious=0)
    with BagSource([tmp_path / "spin.bag"]) as source:
        scans = list(bag_laser_scans(source, None))
    odom = PlanarTrack(track.stamps, track.x, track.y, track.yaw)
    per_beam = project_scans(scans, odom)
    for s in scans:
        s.offsets = np.zeros_like(s.offsets)  # as if every beam were fired at the stamp
    at_stamp = project_scans(scans, odom)
    assert np.mean(distance_to_plan(per_beam.points, plan) < 0.02) > 0.99
    assert np.mean(distance_to_plan(at_stamp.points, plan) < 0.02) < 0.6


def test_chunks_and_a_tum_trajectory_give_the_same_map(office_bag, tmp_path: Path) -> None:
    bag, _, sim = office_bag
    small = build_map2d([bag], Map2dConfig(chunk_rays=1000))
    large = build_map2d([bag], Map2dConfig())
    np.testing.assert_array_equal(small.scan_map.points, large.scan_map.points)
    np.testing.assert_array_equal(small.noise, large.noise)
    t = sim["track"]
    tum = tmp_path / "truth_tum.txt"
    rotation = Rotation.from_euler("z", t.yaw[:, None])
    write_tum(Trajectory(t.stamps, np.column_stack([t.x, t.y, 0 * t.x]), rotation), tum)
    from_tum = build_map2d([bag], Map2dConfig(trajectory=tum))
    # the truth at 200 Hz against odometry at 50 Hz: apart only where a turn begins or ends
    apart = np.linalg.norm(from_tum.scan_map.points - large.scan_map.points, axis=1)
    assert np.mean(apart < 2e-3) > 0.99 and apart.max() < 0.05


def test_bad_input_is_one_line_and_writes_nothing(office_bag, tmp_path: Path) -> None:
    bag, _, _ = office_bag
    out = tmp_path / "o"
    result = CliRunner().invoke(app, ["map2d", str(bag), "--scan", "/nope", "--out", str(out)])
    assert result.exit_code == 2 and "/nope" in result.output and "/scan" in result.output
    result = CliRunner().invoke(app, ["map2d", str(bag), "--odom", "/scan", "--out", str(out)])
    assert result.exit_code == 2 and "not nav_msgs/msg/Odometry" in result.output
    result = CliRunner().invoke(app, ["map2d", str(bag), "--eps", "-1", "--out", str(out)])
    assert result.exit_code == 2 and "dbscan.eps" in result.output
    assert not out.exists()


@pytest.mark.parametrize("fmt", ["ros2-sqlite3", "ros2-mcap"])
def test_ros2_bags(fmt: str, tmp_path: Path) -> None:
    plan = office()
    scanner = PlanarScanner(increment=np.deg2rad(2.0), noise=0.005, range_max=10)
    drive = LaserDrive(np.array([[1, 1], [2.5, 1]]), speed=1.0)
    path = tmp_path / "drive"
    simulate_laser_bag(path, plan, drive, scanner, seed=2, spurious=0, fmt=fmt)
    result = build_map2d([path], Map2dConfig())
    assert result.scan_map.counts["scans"] == 14
    assert np.mean(distance_to_plan(result.scan_map.points, plan) < 0.02) > 0.99


def test_a_scanner_mounted_off_the_base_needs_its_laser_pose(tmp_path: Path) -> None:
    plan = office()
    scanner = PlanarScanner(increment=np.deg2rad(2.0), noise=0.005, range_max=10)
    drive = LaserDrive(np.array([[1, 1], [3, 1], [3, 3]]), speed=1.0)
    mount = (0.3, -0.1, 0.2)  # 30 cm ahead, 10 cm to the right, turned 11°
    bag = tmp_path / "mounted.bag"
    simulate_laser_bag(bag, plan, drive, scanner, seed=4, spurious=0, laser_pose=np.array(mount))
    placed = build_map2d([bag], Map2dConfig(laser_pose=mount))
    assert np.mean(distance_to_plan(placed.scan_map.points, plan) < 0.02) > 0.99
    ignored = build_map2d([bag], Map2dConfig())
    assert np.mean(distance_to_plan(ignored.scan_map.points, plan) < 0.02) < 0.5
    result = CliRunner().invoke(
        app, ["map2d", str(bag), "--laser-pose", "0.3,-0.1", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2 and "x,y,yaw" in result.output
