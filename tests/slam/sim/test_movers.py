"""Walkers and vehicles: their paths, how rays meet them, and their points in a simulated drive."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.sim.config import SimConfig
from slam.sim.drives import corridor_y
from slam.sim.lidar import Lidar
from slam.sim.movers import (
    MAST_BACK,
    MAST_RADIUS,
    MAST_TOP,
    VEHICLE_SIZE,
    WALKER_HEIGHT,
    WALKER_RADIUS,
    Mover,
    Route,
    place_movers,
)
from slam.sim.raycast import cast
from slam.sim.scene import CLASS_NAMES, DYNAMIC, GROUND, Scene
from slam.sim.simulation import EPOCH, simulate
from slam.sim.trajectory import Trajectory
from tests.slam.sim.conftest import small_config
from tests.slam.sim.test_simulator import Reference, read_all

TOLERANCE = 0.01  # m: the sim's points are noise-free, the reference is interpolated


def test_route_is_a_closed_smooth_loop() -> None:
    route = Route((2.0, 1.0), (12.0, 1.0), 0.5)
    s = np.linspace(0.0, route.length, 20001)[:-1]
    pos, heading = route.at(s)
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    np.testing.assert_allclose(steps, s[1] - s[0], rtol=1e-3)  # unit speed, no jumps
    assert np.max(np.abs(np.diff(heading))) < 1e-2  # the heading turns smoothly
    assert heading[-1] - heading[0] == pytest.approx(2 * np.pi, abs=1e-2)  # one turn round
    again, _ = route.at(s + route.length)
    np.testing.assert_allclose(again, pos, atol=1e-9)  # and the loop repeats
    np.testing.assert_allclose(pos[:, 1].min(), 0.5)
    np.testing.assert_allclose(pos[:, 1].max(), 1.5)


def test_movers_are_placed_from_the_seed_beside_the_drive() -> None:
    config = SimConfig.model_validate({"movers": {"walkers": 3, "vehicles": 2}})
    movers = place_movers(config)
    assert movers == place_movers(config)
    assert movers != place_movers(config.model_copy(update={"seed": 1}))
    assert [m.kind for m in movers] == ["walker"] * 3 + ["vehicle"] * 2
    driven = corridor_y(config, config.drive.corridor)
    for walker in movers[:2]:  # between the drive's path and the panel edges (1.34 m off it)
        legs = np.abs(walker.route.start[1] + np.array([-1, 1]) * walker.route.radius - driven)
        assert legs.min() - WALKER_RADIUS >= 0.5 - 1e-9 and legs.max() + WALKER_RADIUS < 1.345
    assert movers[0].route.start[1] > driven > movers[1].route.start[1]
    assert movers[2].route.start[0] > config.park.row_length  # a headland
    vehicle_corridors = {m.route.start[1] for m in movers[3:]}
    assert vehicle_corridors == {corridor_y(config, c) for c in (1, 3)}  # free, next to the drive
    t = np.linspace(0.0, 20.0, 2001)
    for mover, speed in zip(movers, (1.2, 1.2, 1.2, 1.0, 1.0), strict=True):
        xy, _ = mover.pose(t)
        travelled = np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()
        assert travelled / 20.0 == pytest.approx(speed, rel=0.05)


def _aimed_rays(scene: Scene, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An origin on the corridor's centre line 3 m east of the walker, 1 m above the ground, and
    rays at points of the walker's axis (0.3 to 1.5 m up) and at the ground 0.6 m behind it."""
    xy = scene.movers[0].pose(np.array([t]))[0][0]
    origin_xy = np.array([xy[0] + 3.0, corridor_y(scene.config, scene.config.drive.corridor)])
    origin = np.r_[origin_xy, scene.height(origin_xy, rough=False) + 1.0]
    ground = float(scene.height(xy, rough=False))
    away = (xy - origin_xy) / np.linalg.norm(xy - origin_xy)
    behind = xy + 0.6 * away
    targets = np.r_[
        [np.r_[xy, ground + h] for h in (0.3, 0.8, 1.2, 1.5)],
        [np.r_[behind, scene.height(behind)]],
    ]
    d = targets - origin
    return origin, d / np.linalg.norm(d, axis=1, keepdims=True), np.linalg.norm(d[:, :2], axis=1)


def test_a_walker_stops_rays_where_it_stands_at_the_column_time() -> None:
    config = small_config(vegetation={"level": "none"}, movers={"walkers": 1})
    scene, empty = Scene(config), Scene(small_config(vegetation={"level": "none"}))
    walker = scene.movers[0]
    t = ((walker.route.leg / 2 - walker.phase) % walker.route.length) / walker.speed  # mid-leg
    origin, D, horizontal = _aimed_rays(scene, t)

    def hits(scene: Scene, time: float, column_time: float | None = None):
        times = None if column_time is None else np.array([column_time])
        return cast(
            scene, origin[None], np.zeros(len(D), int), D, time, np.random.default_rng(0), 80.0,
            origin_times=times,
        )  # fmt: skip

    at_column = hits(scene, t + 1.0, column_time=t)
    assert np.all(at_column.cls == DYNAMIC)
    entry = (horizontal - WALKER_RADIUS) / np.linalg.norm(D[:, :2], axis=1)
    np.testing.assert_allclose(at_column.t[:4], entry[:4], atol=1e-6)
    without = hits(empty, t + 1.0, column_time=t)
    assert without.cls[4] == GROUND  # the ground behind the walker, hidden by it
    assert without.t[4] == pytest.approx(horizontal[4] / np.linalg.norm(D[4, :2]), rel=0.02)
    assert at_column.t[4] < 0.9 * without.t[4]
    # A second later the walker has gone 1.2 m on: the same rays reach what lies behind.
    assert not np.any(hits(scene, t + 1.0).cls == DYNAMIC)


def test_each_column_sees_the_walker_where_it_is_when_the_column_fires() -> None:
    """A walker coming up behind the standing mower, seen by the first and the last columns of a
    sweep (0.1 s, 12 cm of walking apart): every point on its surface at its own column's time."""
    config = small_config(vegetation={"level": "none"}, lidar={"range_noise": 0.0})
    scene = Scene(config)
    trajectory, lidar = Trajectory(config, scene), Lidar(config.lidar)
    y = corridor_y(config, config.drive.corridor) + 0.3  # its out leg on the drive's path
    walker = Mover(
        "walker", Route((-12.0, y), (-5.0, y), 0.3), speed=1.2, phase=1.0,
        sway=0.0, sway_hz=1.0, sway_phase=0.0, meander=0.0, meander_wavelength=8.0, meander_phase=0.0,
    )  # fmt: skip
    scene.movers = (walker,)
    start = 1.0  # the mower stands still; the walker is 3.6 m behind it
    points, cls = lidar.sweep(scene, trajectory, start, np.random.default_rng(0))
    hit = (cls == DYNAMIC) & (points["range"] > 0)
    assert hit.sum() > 100
    t = start + points["t"][hit] * 1e-9
    xyz = np.c_[points["x"][hit], points["y"][hit], points["z"][hit]].astype(np.float64)
    world = trajectory.position(t) + np.einsum(
        "nij,nj->ni", trajectory.rotation(t).as_matrix(), xyz
    )
    axis, _ = walker.pose(t)
    np.testing.assert_allclose(
        np.linalg.norm(world[:, :2] - axis, axis=1), WALKER_RADIUS, atol=3e-3
    )


@pytest.fixture(scope="module")
def mover_sim(tmp_path_factory: pytest.TempPathFactory):
    """3 s in a 30 m park (every mover within the LiDAR's range) without range noise: each
    point where the ray met a surface."""
    config = small_config(
        park={"row_length": 30.0},
        lidar={"range_noise": 0.0},
        vegetation={"level": "low"},
        movers={"walkers": 2, "vehicles": 1},
        drive={"seconds": 3.0, "standstill": 1.0},
    )
    out = tmp_path_factory.mktemp("mover_sim")
    return config, simulate(config, Path(out))


def _inside_mover(scene: Scene, index: int, points: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Whether each world point lies on mover `index` at time t."""
    mover = scene.movers[index]
    xy, heading = mover.pose(t)
    ground = scene.height(xy, rough=False)
    rel = points[:, :2] - xy
    z = points[:, 2] - ground
    if mover.kind == "walker":
        return (np.linalg.norm(rel, axis=1) <= WALKER_RADIUS + TOLERANCE) & (
            np.abs(z - WALKER_HEIGHT / 2) <= WALKER_HEIGHT / 2 + TOLERANCE
        )
    c, s = np.cos(heading), np.sin(heading)
    along, across = c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]
    body = (
        (np.abs(along) <= VEHICLE_SIZE[0] / 2 + TOLERANCE)
        & (np.abs(across) <= VEHICLE_SIZE[1] / 2 + TOLERANCE)
        & (np.abs(z - VEHICLE_SIZE[2] / 2) <= VEHICLE_SIZE[2] / 2 + TOLERANCE)
    )
    mast = (np.hypot(along + MAST_BACK, across) <= MAST_RADIUS + TOLERANCE) & (
        z <= MAST_TOP + TOLERANCE
    )
    return body | mast


def test_dynamic_points_lie_on_the_movers(mover_sim) -> None:
    config, result = mover_sim
    out = result.out_dir
    scans, _, _ = read_all(out)
    labels = np.load(out / "labels.npz")
    assert tuple(labels["class_names"]) == CLASS_NAMES and CLASS_NAMES[-1] == "dynamic"
    ref = Reference(out / "reference_tum.txt")
    scene = Scene(config)
    seen = np.zeros(len(scene.movers), int)
    for k, scan in enumerate(scans):
        dynamic = labels["labels"][k][scan.source_index] == DYNAMIC
        t = scan.absolute_times()[dynamic]
        world = ref.position(t) + ref.rotation(t).apply(scan.points[dynamic])
        on = np.array([_inside_mover(scene, i, world, t - EPOCH) for i in range(len(seen))])
        assert np.all(on.any(axis=0)), f"scan {k}: dynamic points away from every mover"
        seen += on.any(axis=1)
    assert np.all(seen > len(scans) // 2)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["label_stats"]["fraction"]["dynamic"] > 0
    assert [m["kind"] for m in meta["movers"]["list"]] == ["walker", "walker", "vehicle"]


def test_movers_csv_holds_their_paths(mover_sim) -> None:
    config, result = mover_sim
    scene = Scene(config)
    with open(result.out_dir / "movers.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 31  # 3 s at 10 Hz, both ends
    walker = [r for r in rows if r["mover"] == "1"]
    t = np.array([float(r["stamp"]) for r in walker]) - EPOCH
    xy, _ = scene.movers[1].pose(t)
    np.testing.assert_allclose([[float(r["x"]), float(r["y"])] for r in walker], xy, atol=1e-4)


def test_movers_are_the_same_on_every_worker(tmp_path: Path) -> None:
    """Workers rebuild the scene from the config: the movers come out where they are in-process."""
    config = small_config(park={"row_length": 30.0}, movers={"walkers": 2}, drive={"seconds": 0.5})
    a = simulate(config, tmp_path / "a", workers=1)
    b = simulate(config, tmp_path / "b", workers=2)
    la, lb = (np.load(r.out_dir / "labels.npz")["labels"] for r in (a, b))
    assert np.count_nonzero(la == DYNAMIC) > 0
    np.testing.assert_array_equal(la, lb)


def test_cli_movers_flags(tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(app, ["simulate", str(tmp_path / "bad"), "--walkers", "-1"])
    assert result.exit_code == 2 and "--walkers" in result.output
    out = tmp_path / "sim"
    args = ["simulate", str(out), "--seconds", "0.3", "--columns", "512", "--workers", "1"]
    result = runner.invoke(app, [*args, "--walkers", "2", "--vehicles", "1"])
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "meta.json").read_text())
    assert (meta["config"]["movers"]["walkers"], meta["config"]["movers"]["vehicles"]) == (2, 1)
    assert meta["movers"]["file"] == "movers.csv" and (out / "movers.csv").is_file()
