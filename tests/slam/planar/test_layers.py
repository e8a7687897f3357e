"""Layered scans (the swiftlet-house study): circles, ICP on a wall map, half-cups on a wall."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.planar.circles import fit_circle
from slam.planar.icp2d import icp_to_walls, transform
from slam.planar.layers import LayersConfig, analyse_layers
from slam.sim.planar.floor_plan import PlanarScanner
from slam.sim.planar.scenes import NEST_WALLS as WALLS
from slam.sim.planar.scenes import NESTS, layer_scans, nest_layer, write_layer_files

HEIGHTS = [round(0.01 * k, 3) for k in range(25)]
CUPS = [(n.x, n.radius, n.bottom, n.top) for n in NESTS]


def test_circle_fit_exact_and_on_a_short_noisy_arc() -> None:
    a = np.linspace(0.3, 2.0, 30)
    pts = np.column_stack([0.5 + 0.04 * np.cos(a), -1 + 0.04 * np.sin(a)])
    c = fit_circle(pts)
    assert c.centre == pytest.approx([0.5, -1.0], abs=1e-9) and c.radius == pytest.approx(0.04)
    noisy = pts + np.random.default_rng(0).normal(0, 0.001, pts.shape)
    on_line = fit_circle(noisy, (np.array([0.0, -1.0]), np.array([1.0, 0.0])))
    assert on_line.centre[1] == pytest.approx(-1.0, abs=1e-12)  # kept on the line
    assert on_line.radius == pytest.approx(0.04, abs=0.001)
    assert fit_circle(pts[:2]) is None


def test_icp_puts_a_scan_back_on_its_walls() -> None:
    scans, poses = layer_scans(HEIGHTS, moved=True)
    placement = icp_to_walls(scans[10], WALLS)  # a layer with all three cups
    assert placement.pose[:2] == pytest.approx(poses[10][:2], abs=0.001)
    assert placement.pose[2] == pytest.approx(poses[10][2], abs=0.001)
    assert placement.rmse < 0.002
    moved = transform(scans[10], placement.pose)
    assert np.median(np.abs(moved[:, 1] - 0.8)[moved[:, 1] > 0.79]) < 0.002


def test_half_cups_radii_within_3_mm_and_their_extent_over_the_layers() -> None:
    scans, _ = layer_scans(HEIGHTS, moved=True, seed=1)
    cloud, layers, objects = analyse_layers(scans, HEIGHTS, LayersConfig(), WALLS)
    assert cloud.shape[1] == 3 and set(np.unique(cloud[:, 2])) == set(HEIGHTS)
    assert len(objects) == len(CUPS)
    for obj, (x, r, z0, z1) in zip(
        sorted(objects, key=lambda o: o.centres[0][0]), CUPS, strict=True
    ):
        assert np.mean(obj.centres, axis=0) == pytest.approx([x, 0.8], abs=0.003)
        assert np.max(np.abs(np.array(obj.radii) - r)) < 0.003
        assert min(obj.heights) == pytest.approx(z0, abs=0.011)
        assert max(obj.heights) == pytest.approx(z1, abs=0.011)
    for layer in layers:  # every layer's wall is the nest wall, well fitted
        assert abs(layer.wall.distance(np.array([[0.0, 0.8]]))[0]) < 0.002
        assert layer.wall_rmse < 0.002


def test_without_the_wall_map_a_moved_scanner_smears_the_objects() -> None:
    """What ICP is for: set down off by centimetres, the layers no longer line up."""
    scans, _ = layer_scans(HEIGHTS, moved=True, seed=1)
    _, _, objects = analyse_layers(scans, HEIGHTS, LayersConfig())
    assert len(objects) > len(CUPS)


def test_layers_cli_with_csv_layers_heights_and_a_wall_map(tmp_path: Path) -> None:
    scans, _ = layer_scans(HEIGHTS, moved=True, seed=2)
    files, walls = write_layer_files(tmp_path, scans)
    out = tmp_path / "nests"
    args = ["layers", *map(str, files), "--height-step", "0.01", "--wall-map", str(walls)]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "layers.json").read_text())
    radii = sorted(o["median_radius_m"] for o in report["objects"])
    assert radii == pytest.approx([c[1] for c in CUPS], abs=0.003)
    assert len(report["layers"]) == len(HEIGHTS)
    assert all(lr["placement"]["rmse_m"] < 0.003 for lr in report["layers"])
    rows = np.loadtxt(out / "objects.csv", delimiter=",", skiprows=1)
    assert rows.shape == (3, 8)
    assert (out / "layers.png").stat().st_size > 10_000 and (out / "cloud.ply").exists()
    # heights must match the scans
    bad = CliRunner().invoke(
        app, [*args[:-4], "--heights", "0.1,0.2", "--out", str(tmp_path / "x")]
    )
    assert bad.exit_code == 2 and "2 heights for 25 scans" in bad.output
    assert not (tmp_path / "x").exists()
    walls.write_text("1,2,3\n")
    bad = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "walls.csv" in bad.output


def test_layers_from_a_bag_with_a_heights_file(tmp_path: Path) -> None:
    from slam.io.bag_writer import BagWriter

    heights = HEIGHTS[::2]
    scanner = PlanarScanner(increment=np.deg2rad(0.1), noise=0.001, range_max=5)
    rng = np.random.default_rng(3)
    bag = tmp_path / "layers.bag"
    with BagWriter(bag, "ros1") as writer:
        for k, h in enumerate(heights):  # one message per layer, no-returns as inf
            writer.write_laserscan(
                "/scan",
                1.0 + k,
                "laser",
                angle_min=scanner.angle_min,
                angle_increment=scanner.increment,
                ranges=scanner.scan(nest_layer(h), np.zeros(3), rng),
                range_min=0.05,
                range_max=5.0,
            )
    listed = tmp_path / "heights.txt"
    listed.write_text("\n".join(map(str, heights)) + "\n")
    out = tmp_path / "nests"
    result = CliRunner().invoke(
        app, ["layers", str(bag), "--heights", str(listed), "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    report = json.loads((out / "layers.json").read_text())
    assert [lr["height"] for lr in report["layers"]] == heights
    assert all(lr["points"] > 2000 for lr in report["layers"])
    radii = sorted(o["median_radius_m"] for o in report["objects"])
    assert radii == pytest.approx([c[1] for c in CUPS], abs=0.003)
