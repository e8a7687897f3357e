"""More bad input: each named in one line with exit code 2, or skipped and counted;
no file the user had is touched and nothing half-written is left behind."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1 import Writer as Ros1Writer

from slam.config import SlamConfig
from slam.io.laser_angles import check_laser_angles
from slam.io.messages import laserscan_message, odometry_message
from slam.study.cells import BagInput, Cell, GnssScenario
from slam.study.runner import _failed
from slam.study.task_errors import TaskError
from slam.study.tasks import front_end_task, run_cell
from tests.bagmaker import RawBag, make_cloud, to_ns, typestore
from tests.slam.cli.test_cli_bad_input import _bag_with_cloud, assert_one_line_error, run

T0 = 1_700_000_000.0


def _tum(path: Path, n: int = 40, shift: float = 0.0) -> np.ndarray:
    """A straight drive at 1 m/s sampled at 10 Hz, as TUM rows; written to `path`."""
    t = T0 + 0.1 * np.arange(n)
    rows = np.c_[t, 0.1 * np.arange(n) + shift, np.zeros((n, 2)), np.tile([0, 0, 0, 1.0], (n, 1))]
    np.savetxt(path, rows)
    return rows


def _unchanged(path: Path):
    """A check that `path` still holds the bytes it holds now."""
    before = path.read_bytes()
    return lambda: path.read_bytes() == before


def test_evaluate_skips_and_counts_nan_rows(tmp_path: Path) -> None:
    ref, est = tmp_path / "ref.txt", tmp_path / "est.txt"
    truth = _tum(ref)
    truth[12, 0] = np.nan
    np.savetxt(ref, truth)
    rows = _tum(est, shift=0.05)
    rows[5, 1], rows[9, 7] = np.nan, np.inf
    np.savetxt(est, rows)
    kept = _unchanged(est)
    out = tmp_path / "out"
    result = run(
        "evaluate", str(est), "-r", str(ref), "--out", str(out), "--align", "none", "--no-plots"
    )
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert warnings == [
        f"warning: {ref}: skipped 1 rows with NaN or inf",
        f"warning: {est}: skipped 2 rows with NaN or inf",
    ]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["estimate_excluded"] == {"non_finite_rows": 2}
    assert metrics["reference_excluded"] == {"non_finite_rows": 1}
    assert metrics["epochs"] == 40 - 1  # the estimate interpolated over its two gaps
    assert metrics["global_error"]["mean"] == pytest.approx(0.05)
    assert "rows skipped: non_finite_rows 2" in (out / "report.md").read_text()
    assert kept()


def test_evaluate_file_without_a_finite_row(tmp_path: Path) -> None:
    ref, est = tmp_path / "ref.txt", tmp_path / "est.txt"
    _tum(ref)
    est.write_text("# t x y z qx qy qz qw\n" + "nan 0 0 0 0 0 0 1\n" * 3)
    out = tmp_path / "out"
    assert_one_line_error(
        run("evaluate", str(est), "-r", str(ref), "--out", str(out)),
        str(est),
        "no row without NaN or inf (3 rows)",
    )
    assert not out.exists()


def test_zero_quaternion_names_the_line(tmp_path: Path) -> None:
    ref, est = tmp_path / "ref.txt", tmp_path / "est.txt"
    _tum(ref)
    rows = _tum(est)
    rows[[3, 7], 4:8] = 0
    est.write_text("# t x y z qx qy qz qw\n" + "".join(" ".join(map(str, r)) + "\n" for r in rows))
    kept, out = _unchanged(est), tmp_path / "out"
    assert_one_line_error(
        run("evaluate", str(est), "-r", str(ref), "--out", str(out)),
        str(est),
        "line 5: zero quaternion",
        "in 2 of 40 rows",
    )
    assert not out.exists() and kept()


def _laser_bag(path: Path, odometry_nan_at: int | None = None, angle_max: float | None = None):
    """/odom at 20 Hz and /scan at 10 Hz (90 rays over 180°) for 1 s; one odometry pose NaN, or
    the scans' angle_max replaced."""
    with RawBag(path, "ros1") as bag:
        for k in range(20):
            pose = np.array([np.nan if k == odometry_nan_at else 0.05 * k, 0.0, 0.0])
            msg = odometry_message(bag.ts, T0 + 0.05 * k, pose)
            bag.write("/odom", "nav_msgs/msg/Odometry", msg, T0 + 0.05 * k)
        for k in range(5):
            msg = laserscan_message(
                bag.ts, T0 + 0.1 + 0.1 * k, "base_link", -np.pi / 2, np.pi / 89,
                np.full(90, 3.0), 0.1, 10.0, 1e-5, 0.01,
            )  # fmt: skip
            if angle_max is not None:
                msg.angle_max = angle_max
            bag.write("/scan", "sensor_msgs/msg/LaserScan", msg, T0 + 0.1 + 0.1 * k)


def test_map2d_nan_odometry(tmp_path: Path) -> None:
    bag, out = tmp_path / "scout.bag", tmp_path / "map"
    _laser_bag(bag, odometry_nan_at=7)
    kept = _unchanged(bag)
    assert_one_line_error(
        run("map2d", str(bag), "--out", str(out)),
        str(bag),
        "topic '/odom'",
        "1 of 20 odometry messages have a NaN or inf pose",
        "message 7 (stamp 1700000000.350)",
    )
    assert not out.exists() and kept()


def test_laserscan_angle_increment_contradicting_its_span(tmp_path: Path) -> None:
    bag, out = tmp_path / "scout.bag", tmp_path / "map"
    _laser_bag(bag, angle_max=np.pi)  # 90 rays of 2° from -90° end at 88°, not 180°
    fragments = (
        "topic '/scan'",
        "angle_increment 0.0352988",
        "angle_min -1.5708",
        "angle_max 3.14159",
    )
    assert_one_line_error(run("map2d", str(bag), "--out", str(out)), *fragments, "90 ranges")
    assert_one_line_error(run("info", str(bag)), *fragments)
    assert not out.exists()


@pytest.mark.parametrize("steps", [359, 360, 359.3, 360.4])
def test_laserscan_angles_of_either_driver_convention_pass(steps: float) -> None:
    """angle_max at the last ray (n - 1 increments) or a full turn (n), rounding included."""
    inc = 2 * np.pi / 360
    msg = SimpleNamespace(
        ranges=[1.0] * 360, angle_min=0.0, angle_max=steps * inc, angle_increment=inc
    )
    check_laser_angles(msg, "t")
    msg.angle_increment = -inc  # mounted upside down: decreasing angles
    msg.angle_max = -msg.angle_max
    check_laser_angles(msg, "t")


def test_cloud_data_longer_than_its_layout(tmp_path: Path) -> None:
    path = tmp_path / "long.bag"
    _bag_with_cloud(path, lambda m: setattr(m, "data", np.r_[m.data, np.zeros(48, np.uint8)]))
    assert_one_line_error(
        run("info", str(path)),
        "long.bag",
        "topic '/points'",
        "cloud data has 432 bytes, more than its layout's 384",
        "width 8, point_step 48",
    )


def test_info_config_topic_not_in_the_bag(tmp_path: Path) -> None:
    path = tmp_path / "run.bag"
    with RawBag(path, "ros1") as bag:
        msg, _ = make_cloud(bag.ts, "ouster", 5.0, np.random.default_rng(0), width=8)
        bag.write("/points", "sensor_msgs/msg/PointCloud2", msg, 5.1)
        bag.write("/odom", "nav_msgs/msg/Odometry", odometry_message(bag.ts, 5.0, np.zeros(3)), 5.1)
    config = tmp_path / "c.yaml"
    config.write_text("input:\n  scan_topic: /ouster/points\n")
    assert_one_line_error(
        run("info", str(path), "--config", str(config)),
        "c.yaml: input.scan_topic",
        "topic '/ouster/points' does not exist (topics: /odom, /points)",
    )
    config.write_text("input:\n  gnss_topic: /fix\n")
    assert_one_line_error(
        run("info", str(path), "-c", str(config)), "c.yaml: input.gnss_topic", "'/fix'"
    )


def _chunked_bag(path: Path, compression: str | None) -> list[tuple[int, int]]:
    """Six clouds in chunks of about 4 kB; each chunk's data position and size."""
    ts = typestore("ros1")
    writer = Ros1Writer(path)
    if compression is not None:
        writer.set_compression(getattr(Ros1Writer.CompressionFormat, compression))
    writer.chunk_threshold = 4000
    with writer:
        conn = writer.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=ts)
        rng = np.random.default_rng(0)
        for k in range(6):
            msg, _ = make_cloud(ts, "ouster", 5.0 + 0.1 * k, rng)
            data = ts.serialize_ros1(msg, "sensor_msgs/msg/PointCloud2")
            writer.write(conn, to_ns(5.1 + 0.1 * k), data)
    with Ros1Reader(path) as reader:
        return [
            (reader.chunks[i.pos].datapos, reader.chunks[i.pos].datasize)
            for i in reader.chunk_infos
        ]


@pytest.mark.parametrize(
    "compression,offset,fragment",
    [
        ("LZ4", None, "bag is truncated or corrupt (RuntimeError: LZ4F_decompress"),
        ("BZ2", None, "bag is truncated or corrupt ("),
        (None, 0, "bag is truncated or corrupt (ReaderError: Header"),  # a record's header
        (None, 120, "topic '/points': the message recorded at 5.200 s is corrupt"),  # its fields
    ],
)
def test_corrupt_chunk_is_named(
    tmp_path: Path, compression: str | None, offset: int | None, fragment: str
) -> None:
    """64 bytes overwritten in the second chunk: in the middle of compressed data, or at a byte
    of an uncompressed one."""
    path = tmp_path / "run.bag"
    chunks = _chunked_bag(path, compression)
    assert len(chunks) >= 3
    start, size = chunks[1]
    data = bytearray(path.read_bytes())
    at = start + (size // 2 if offset is None else offset)
    data[at : at + 64] = b"\x5a" * 64
    path.write_bytes(bytes(data))
    assert_one_line_error(
        run("info", str(path)), fragment, f"chunk 2 of {len(chunks)} (byte ", f"of {path}"
    )


def test_study_unknown_filter_refused_before_any_work(tmp_path: Path) -> None:
    spec, out = tmp_path / "study.yaml", tmp_path / "out"
    spec.write_text("name: s\nbags: [{path: run.bag}]\nfilters: [none, 'min_height,dbscn']\n")
    (tmp_path / "run.bag").write_bytes(b"")
    assert_one_line_error(
        run("compare", str(spec), "--out", str(out)),
        "study.yaml",
        "filters.1 'min_height,dbscn'",
        "unknown filter 'dbscn' (available: ",
        "dbscan",
    )
    assert not out.exists()


def test_study_unreadable_bag_is_its_cells_one_line_error(tmp_path: Path) -> None:
    """What the worker runs: the front end hands the bad bag on as a value (no exception, so no
    worker traceback), the cell passes it on, and it is recorded as the cell's one line."""
    broken = tmp_path / "broken.bag"
    broken.write_text("my notes, not a bag\n")
    kept = _unchanged(broken)
    bag = BagInput("broken", (broken,), (), None, False, "0" * 32)
    base = SlamConfig().model_dump(mode="json")
    front = front_end_task(bag, "none", base, tmp_path / "cache")
    assert isinstance(front, TaskError)
    assert front.message.startswith(f"{broken}: not a readable ROS bag")
    cell = Cell("broken", "none", GnssScenario("all"))
    cells_dir = tmp_path / "cells"
    cells_dir.mkdir()
    spec = SimpleNamespace(cell_plots=False, align="auto")
    assert run_cell(cell, bag, front, spec, base, (cells_dir, tmp_path / "cache"), "id") is front
    assert not any(cells_dir.iterdir())
    row = _failed(cell, SimpleNamespace(status="finished", result=lambda: front), cells_dir, "id")
    assert row["status"] == "failed" and row["error"] == front.message
    record = json.loads((cells_dir / cell.id / "cell.json").read_text())
    assert record["row"]["error"] == front.message
    assert "Traceback" not in (cells_dir / cell.id / "error.txt").read_text()
    assert kept()
