from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.io import Scan, open_source
from slam.io.bag_source import BagSource
from slam.sim.simulation import simulate
from tests.slam.sim.conftest import small_config

runner = CliRunner()


def short_row(factory: pytest.TempPathFactory, level: str, start_x: float) -> Path:
    """A 3 s row drive at 512 columns, started beside the corridor's panels."""
    config = small_config(vegetation={"level": level}, drive={"seconds": 3.0, "start_x": start_x})
    return simulate(config, factory.mktemp(f"{level}_row")).bag


@pytest.fixture(scope="module")
def low_row(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return short_row(tmp_path_factory, "low", 3.0)


def raw(path: Path) -> list[tuple[str, int, bytes]]:
    with BagSource([path]) as s:
        return [(c.topic, t, bytes(d)) for c, t, d in s.raw_messages(list(s.reader.connections))]


def test_filter_rewrites_only_the_clouds(low_row: Path, tmp_path: Path) -> None:
    out = tmp_path / "ground_removed.bag"
    result = runner.invoke(
        app, ["filter", str(low_row), str(out), "--filter", "crop,ransac_ground"]
    )
    assert result.exit_code == 0, result.output
    assert "ransac_ground" in result.output and "ms per scan" in result.output
    before, after = raw(low_row), raw(out)
    assert [(t, s) for t, s, _ in before] == [(t, s) for t, s, _ in after]
    for (topic, _, a), (_, _, b) in zip(before, after, strict=True):
        assert (a == b) == (topic != "/ouster/points")
    with open_source([low_row]) as s_in, open_source([out]) as s_out:
        pairs = zip(s_in.records(["scan"]), s_out.records(["scan"]), strict=True)
        for a, b in pairs:
            assert isinstance(a, Scan) and isinstance(b, Scan)
            assert b.stamp == a.stamp and 0 < len(b) < len(a)
            assert (
                b.time is not None and b.ring is not None and b.intensity is not None
            )  # all fields kept


def test_score_filter_meets_the_ground_targets(low_row: Path) -> None:
    result = runner.invoke(
        app, ["score-filter", str(low_row), "--config", "ransac_ground", "--json"]
    )
    assert result.exit_code == 0, result.output
    scores = json.loads(result.output[result.output.index("{") :])
    classes = scores["classes"]
    assert classes["ground"]["removed"] >= 0.97
    assert classes["panel"]["kept"] >= 0.95
    assert classes["pole"]["kept"] >= 0.85
    assert scores["scans"] == 30 and scores["filters"][0]["filter"] == "ransac_ground"


def test_filter_bad_input(low_row: Path, tmp_path: Path) -> None:
    r = runner.invoke(app, ["filter", str(low_row), str(tmp_path / "o.bag"), "--filter", "ransak"])
    assert r.exit_code == 2 and "unknown filter 'ransak'" in r.output
    assert not (tmp_path / "o.bag").exists()
    r = runner.invoke(app, ["filter", str(low_row), str(tmp_path / "o.bag")])
    assert r.exit_code == 2 and "--filter" in r.output
    r = runner.invoke(
        app,
        ["score-filter", str(low_row), "--filter", "none", "--labels", str(tmp_path / "nope.npz")],
    )
    assert r.exit_code == 2 and "nope.npz" in r.output


def test_filters_lists_parameters() -> None:
    r = runner.invoke(app, ["filters"])
    assert r.exit_code == 0
    for text in ("ransac_ground", "height_gate", "min_height", "presets"):
        assert text in r.output


@pytest.fixture(scope="module")
def high_row(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return short_row(tmp_path_factory, "high", 5.0)


def test_score_filter_meets_the_panel_pole_targets(high_row: Path) -> None:
    result = runner.invoke(app, ["score-filter", str(high_row), "--config", "panel_pole", "--json"])
    assert result.exit_code == 0, result.output
    classes = json.loads(result.output[result.output.index("{") :])["classes"]
    dropped = (
        classes["vegetation"]["points"] * classes["vegetation"]["removed"]
        + classes["ground"]["points"] * classes["ground"]["removed"]
    )
    assert dropped / (classes["vegetation"]["points"] + classes["ground"]["points"]) >= 0.97
    assert classes["panel"]["kept"] >= 0.90
    assert classes["pole"]["kept"] >= 0.80


def test_filter_levels_min_height_with_the_bags_imu(tmp_path: Path) -> None:
    import numpy as np
    from scipy.spatial.transform import Rotation

    from slam.io.pointcloud2 import make_pointcloud2
    from tests.bagmaker import RawBag, header, imu_msg

    rng = np.random.default_rng(0)
    world = np.vstack(
        [
            np.c_[rng.uniform(-20, 20, (3000, 2)), np.full(3000, -1.0)],
            np.c_[rng.uniform(-20, 20, (300, 2)), np.zeros(300)],
        ]
    )
    tilt = Rotation.from_euler("y", 8, degrees=True)
    local = tilt.inv().apply(world)
    pts = np.zeros(len(local), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    pts["x"], pts["y"], pts["z"] = local.T
    bag_in, bag_out = tmp_path / "tilted.bag", tmp_path / "levelled.bag"
    with RawBag(bag_in, "ros1") as bag:
        for k in range(10):
            bag.write(
                "/imu",
                "sensor_msgs/msg/Imu",
                imu_msg(bag.ts, 9.8 + 0.02 * k, np.zeros(3), tilt.inv().apply([0, 0, 9.81])),
                9.8 + 0.02 * k,
            )
        bag.write(
            "/points",
            "sensor_msgs/msg/PointCloud2",
            make_pointcloud2(bag.ts, header(bag.ts, 10.0, "lidar"), pts),
            10.1,
        )
    result = runner.invoke(app, ["filter", str(bag_in), str(bag_out), "--filter", "min_height"])
    assert result.exit_code == 0, result.output
    with open_source([bag_out]) as s:
        (scan,) = list(s.records(["scan"]))
    assert len(scan) == 300  # exactly the points 1 m above the ground, found along gravity
