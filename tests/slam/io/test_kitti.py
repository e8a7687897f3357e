from __future__ import annotations

import lzma
from pathlib import Path

import numpy as np
import pytest

from slam.errors import SlamError
from slam.io import GnssFix, ImuSample, KittiSource, Scan, open_source
from slam.io.kitti import azimuth_time, parse_kitti_timestamps
from slam.io.records import STATUS_GBAS_FIX

OXTS_LINE = (
    "49.011212804408 8.4228850417969 112.83492279053 0.022447 1e-05 -1.2219096732051 -3.3256321640686 "
    "1.1384311814592 3.5147680214713 0.037625160413037 -0.03878884255623 -0.29437452763793 "
    "0.037166856911681 9.9957015129717 -0.30581030960531 -0.19635662515203 9.9942128010936 "
    "-0.017332142869546 0.024792163815438 0.14511808479348 -0.017498934149631 0.021393359392165 "
    "0.14563031426063 0.49229361157748 0.068883960397178 4 10 6 4 0"
)


def stamps(base: str, n: int, offset: float) -> str:
    return "\n".join(f"{base}.{int((offset + 0.1 * i) * 1e9):09d}" for i in range(n)) + "\n"


def make_raw_drive(
    root: Path, n: int = 3, compressed: bool = False
) -> tuple[Path, list[np.ndarray]]:
    drive = root / "2011_09_26" / "2011_09_26_drive_0001_sync"
    velo = drive / "velodyne_points"
    (velo / "data").mkdir(parents=True)
    rng = np.random.default_rng(0)
    scans = []
    for i in range(n):
        pts = rng.uniform(-30, 30, size=(100 + i, 4)).astype(np.float32)
        scans.append(pts)
        if compressed:
            (velo / "data" / f"{i:010d}.bin.xz").write_bytes(lzma.compress(pts.tobytes()))
        else:
            pts.tofile(velo / "data" / f"{i:010d}.bin")
    (velo / "timestamps_start.txt").write_text(stamps("2011-09-26 13:02:25", n, 0.0))
    (velo / "timestamps_end.txt").write_text(stamps("2011-09-26 13:02:25", n, 0.1))
    (velo / "timestamps.txt").write_text(stamps("2011-09-26 13:02:25", n, 0.05))
    oxts = drive / "oxts"
    (oxts / "data").mkdir(parents=True)
    (oxts / "timestamps.txt").write_text(stamps("2011-09-26 13:02:25", n, 0.06))
    (oxts / "data" / "0000000000.txt").write_text(OXTS_LINE + "\n")  # the others missing
    return drive, scans


def test_timestamps_parse_to_utc_seconds(tmp_path: Path) -> None:
    f = tmp_path / "t.txt"
    f.write_text("2011-09-26 13:02:25.964389445\n1970-01-01 00:00:01.5\n")
    np.testing.assert_allclose(parse_kitti_timestamps(f), [1317042145.964389445, 1.5], atol=1e-7)


@pytest.mark.parametrize("compressed", [False, True])
def test_raw_drive_scans_and_oxts(tmp_path: Path, compressed: bool) -> None:
    drive, truth = make_raw_drive(tmp_path, compressed=compressed)
    for named in (drive, tmp_path, tmp_path / "2011_09_26"):  # the drive, or a folder above it
        with open_source([named]) as source:
            assert isinstance(source, KittiSource) and source.format == "kitti-raw"
            records = list(source.records())
    scans = [r for r in records if isinstance(r, Scan)]
    assert [len(s) for s in scans] == [100, 101, 102]
    np.testing.assert_array_equal(scans[1].points, truth[1][:, :3].astype(np.float64))
    np.testing.assert_array_equal(scans[1].intensity, truth[1][:, 3])
    assert scans[0].stamp == pytest.approx(1317042145.0, abs=1e-6)
    assert scans[0].time.min() >= 0 and scans[0].time.max() <= 0.1 + 1e-9
    fix = next(r for r in records if isinstance(r, GnssFix))
    imu = next(r for r in records if isinstance(r, ImuSample))
    assert fix.stamp == imu.stamp == pytest.approx(1317042145.06, abs=1e-6)
    assert fix.status == STATUS_GBAS_FIX and fix.latitude == 49.011212804408
    assert fix.horizontal_std == pytest.approx(0.49229361157748)
    np.testing.assert_allclose(
        imu.linear_acceleration, [-0.29437452763793, 0.037166856911681, 9.9957015129717]
    )
    assert [r.stamp for r in records] == sorted(r.stamp for r in records)


def test_azimuth_time_runs_clockwise_from_behind() -> None:
    # behind (just left of -x), left, front, right, behind (just right of -x): angle decreasing
    pts = np.array([[-1.0, 1e-9, 0], [0, 1, 0], [1, 0, 0], [0, -1, 0], [-1, -1e-9, 0]])
    np.testing.assert_allclose(azimuth_time(pts, 0.1), [0.0, 0.025, 0.05, 0.075, 0.1], atol=1e-9)


def test_odometry_sequence_with_poses(tmp_path: Path) -> None:
    seq = tmp_path / "sequences" / "07"
    (seq / "velodyne").mkdir(parents=True)
    for i in range(2):
        np.ones((5, 4), np.float32).tofile(seq / "velodyne" / f"{i:06d}.bin")
    (seq / "times.txt").write_text("0.0\n0.103\n")
    (tmp_path / "poses").mkdir()
    (tmp_path / "poses" / "07.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 2 0 1 0 0 0 0 1 0\n")
    with open_source([seq]) as source:
        assert source.format == "kitti-odometry"
        scans = list(source.records())
        times, poses = source.ground_truth()
    assert [s.sweep_start for s in scans] == pytest.approx([-0.05, 0.053])
    np.testing.assert_allclose(times, [0.0, 0.103])
    assert poses.shape == (2, 4, 4) and poses[1, 0, 3] == 2


def test_bad_kitti_folders(tmp_path: Path) -> None:
    drive, _ = make_raw_drive(tmp_path)
    (drive / "velodyne_points" / "data" / "0000000001.bin").write_bytes(b"\0" * 17)
    with open_source([drive]) as source, pytest.raises(SlamError, match="0000000001.bin: size 17"):
        list(source.records())
    (drive / "velodyne_points" / "timestamps_start.txt").write_text("2011-09-26 13:02:25.0\n")
    with pytest.raises(SlamError, match="3 scans but 1 timestamps"):
        open_source([drive])


def test_shared_kitti_drive_streams_154_scans(shared_data: Path) -> None:
    with open_source([shared_data / "kitti_raw_2011_09_26_drive_0005"]) as source:
        scans = 0
        for record in source.records(["scan"]):
            scans += 1
            if scans == 1:
                assert 100_000 < len(record) < 130_000
    assert scans == 154
