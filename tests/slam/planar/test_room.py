"""RANSAC lines and the YDLIDAR study's room: walls within 2 cm, dimensions within 1%."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.planar.lines import Line, fit_line, iterations_needed, ransac_line, sequential_lines
from slam.planar.room import RoomConfig, fit_room
from slam.sim.planar.scenes import ROOM_SCANNER as SCANNER_AT
from slam.sim.planar.scenes import ROOM_SIZE, WINDOW, study_room, ydlidar

ROOM_W, ROOM_H = ROOM_SIZE


def scan_room(seed: int = 0, noise: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Angles (rad) and ranges (m) of one YDLIDAR-like scan (0.5°) from inside the room, and the
    points in the scanner's frame; no-returns as range 0, as the YDLIDAR software writes them."""
    scanner = ydlidar(noise)
    ranges = scanner.scan(study_room(), np.array([*SCANNER_AT, 0.0]), np.random.default_rng(seed))
    return scanner.angles, np.where(np.isfinite(ranges), ranges, 0.0)


def room_points(seed: int = 0) -> np.ndarray:
    angles, ranges = scan_room(seed)
    ok = ranges > 0
    return np.column_stack([ranges[ok] * np.cos(angles[ok]), ranges[ok] * np.sin(angles[ok])])


def true_walls() -> list[Line]:
    """The room's walls in the scanner's frame: x = -2.3, x = 3.46, y = -2.1, y = 2.85."""
    x0, y0 = -SCANNER_AT
    return [
        Line(np.array([1.0, 0.0]), x0 + ROOM_W),
        Line(np.array([0.0, 1.0]), y0 + ROOM_H),
        Line(np.array([-1.0, 0.0]), -x0),
        Line(np.array([0.0, -1.0]), -y0),
    ]


def test_iteration_count_for_p_099() -> None:
    assert iterations_needed(0.5, 0.99) == 17  # log(0.01) / log(0.75)
    assert iterations_needed(0.2, 0.99) == 113
    assert iterations_needed(1.0, 0.99) == 1


def test_ransac_finds_a_line_among_outliers_and_each_selection_differs() -> None:
    rng = np.random.default_rng(0)
    far = np.column_stack([np.linspace(-3, 3, 60), np.full(60, 2.0)])  # a long sparse wall
    near = np.column_stack([np.linspace(0, 0.4, 120), np.full(120, 0.5)])  # a dense cabinet face
    clutter = rng.uniform(-3, 3, (80, 2))
    pts = np.vstack([far, near, clutter]) + rng.normal(0, 0.003, (260, 2))
    by_count = ransac_line(pts, 0.02, np.random.default_rng(1), "inliers")
    by_extent = ransac_line(pts, 0.02, np.random.default_rng(1), "extent")
    assert by_count is not None and by_extent is not None
    assert abs(by_count.line.distance(np.array([[0.2, 0.5]]))[0]) < 0.01  # the dense face
    assert abs(by_extent.line.distance(np.array([[0.0, 2.0]]))[0]) < 0.01  # the long wall
    assert by_extent.rmse < 0.006 and by_extent.inliers.sum() >= 60
    # refined by total least squares: the noisy wall's line is level to a fraction of a degree
    assert abs(by_extent.line.normal[0]) < 0.005
    assert ransac_line(pts[:1], 0.02, rng) is None


def test_total_least_squares_is_exact_on_a_line() -> None:
    t = np.linspace(-1, 1, 20)
    line = fit_line(np.column_stack([1 + 0.6 * t, 2 + 0.8 * t]))
    assert line.distance(np.array([[1.0, 2.0], [1.6, 2.8]])) == pytest.approx([0, 0], abs=1e-12)


def test_sequential_ransac_cuts_segments_at_gaps() -> None:
    pts = np.vstack(
        [
            np.column_stack([np.linspace(0, 1, 50), np.zeros(50)]),
            np.column_stack([np.linspace(2, 3, 50), np.zeros(50)]),  # same line, 1 m gap
            np.column_stack([np.full(40, 5.0), np.linspace(0.5, 2.5, 40)]),
        ]
    )
    segments = sequential_lines(pts, 0.01, np.random.default_rng(0), min_inliers=20)
    lengths = sorted(round(s.length, 3) for s in segments)
    assert lengths == [1.0, 1.0, 2.0]


@pytest.mark.parametrize(
    ("grouping", "selection"),
    [("quadrant", "inliers"), ("quadrant_median", "extent"), ("sequential", "rmse")],
)
def test_room_walls_within_2_cm_and_dimensions_within_1_percent(grouping, selection) -> None:
    pts = room_points(seed=2)
    room = fit_room(pts, RoomConfig(grouping=grouping, selection=selection))
    truth = true_walls()
    for wall in room.walls:
        ends = wall.segment.ends
        worst = min(np.max(np.abs(t.distance(ends))) for t in truth)  # nearest true wall
        assert worst < 0.02, (wall.sector, worst)
    a, b = sorted(room.dimensions)
    assert a == pytest.approx(ROOM_H, rel=0.01) and b == pytest.approx(ROOM_W, rel=0.01)
    assert room.area == pytest.approx(ROOM_W * ROOM_H, rel=0.02)
    # the window: a gap of ~1.2 m on the top wall, filled by the fitted segment
    top = min(room.walls, key=lambda w: abs(w.segment.line.distance(np.array([[0, 2.85]]))[0]))
    gap = max(top.gaps, key=lambda g: g[1] - g[0])
    assert gap[1] - gap[0] == pytest.approx(WINDOW[1] - WINDOW[0], abs=0.06)
    window_middle = np.array([[np.mean(WINDOW) - SCANNER_AT[0], ROOM_H - SCANNER_AT[1]]])
    assert np.min(np.linalg.norm(room.filled - window_middle, axis=1)) < 0.02


def test_a_missing_wall_is_an_error() -> None:
    pts = room_points()
    with pytest.raises(ValueError, match="no wall found in sector"):
        fit_room(pts[pts[:, 0] < 1.0], RoomConfig(min_inliers=40))


def write_ydlidar_csv(path: Path, angles: np.ndarray, ranges: np.ndarray) -> None:
    rows = "\n".join(
        f"{math.degrees(a):.3f},{r * 1000:.1f},120" for a, r in zip(angles, ranges, strict=True)
    )
    path.write_text("Angle,Distance,Intensity\n" + rows + "\n")


def test_room_cli_reads_ydlidar_csv_files_and_writes_every_output(tmp_path: Path) -> None:
    files = []
    for seed in range(2):  # two scans from the same place
        files.append(tmp_path / f"scan{seed}.csv")
        write_ydlidar_csv(files[-1], *scan_room(seed))
    out = tmp_path / "room"
    result = CliRunner().invoke(app, ["room", *map(str, files), "--out", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "room.json").read_text())
    a, b = sorted(report["dimensions_m"])
    assert a == pytest.approx(ROOM_H, rel=0.01) and b == pytest.approx(ROOM_W, rel=0.01)
    assert report["counts"]["scans"] == 2 and len(report["walls"]) == 4
    assert all(w["length_m"] > 4.5 for w in report["walls"])
    walls = np.loadtxt(out / "walls.csv", delimiter=",", skiprows=1)
    assert walls.shape == (4, 9)
    filled = np.loadtxt(out / "room_filled.csv", delimiter=",", skiprows=1)
    zeros = sum(int((scan_room(s)[1] == 0).sum()) for s in range(2))
    assert (filled[:, 2] == 0).sum() == report["counts"]["points"] == 2 * 720 - zeros
    assert (filled[:, 2] == 1).sum() == report["filled_points"] > 100
    assert (out / "room.png").stat().st_size > 10_000 and (out / "config.yaml").exists()


def test_room_cli_bad_input_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("angle,distance\n10,abc\n")
    result = CliRunner().invoke(app, ["room", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "bad.csv" in result.output
    assert not (tmp_path / "o").exists()
    result = CliRunner().invoke(
        app, ["room", str(bad), "--grouping", "octant", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2 and "grouping" in result.output


def test_room_from_a_bag_topic(tmp_path: Path) -> None:
    from slam.io.bag_writer import BagWriter

    scanner = ydlidar()
    bag = tmp_path / "room_ros2"  # a ROS2 bag folder
    with BagWriter(bag, "ros2-sqlite3") as writer:
        for k in range(2):
            angles, ranges = scan_room(seed=k)
            writer.write_laserscan(
                "/ydlidar/scan",
                10.0 + k,
                "laser",
                angle_min=angles[0],
                angle_increment=scanner.increment,
                ranges=ranges,
                range_min=0.1,
                range_max=12.0,
            )
    out = tmp_path / "room"
    result = CliRunner().invoke(app, ["room", str(bag), "--out", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "room.json").read_text())
    assert report["counts"]["scans"] == 2
    assert sorted(report["dimensions_m"]) == pytest.approx([ROOM_H, ROOM_W], rel=0.01)
