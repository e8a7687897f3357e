"""KITTI as a second source of scans: raw drives (with OXTS) and odometry sequences.

Raw drive scans are stamped with their sweep start (`timestamps_start.txt`); odometry sequences with
`times.txt`, which marks the forward-facing instant, half a sweep after the start. Per-point time is
derived from the azimuth (the HDL-64E turns clockwise, starting and ending behind the car), as
KITTI itself carries none. Scans may be plain `.bin` or `.bin.xz`.
"""

from __future__ import annotations

import heapq
import lzma
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.records import (
    COVARIANCE_TYPE_APPROXIMATED,
    STATUS_FIX,
    STATUS_GBAS_FIX,
    STATUS_NO_FIX,
    STATUS_SBAS_FIX,
    GnssFix,
    ImuSample,
    Record,
    Scan,
)
from slam.io.source import ALL_KINDS, RecordKind, StreamStats, TopicInfo

KITTI_SWEEP_PERIOD = 0.1


def parse_kitti_timestamps(path: Path) -> np.ndarray:
    """`2011-09-26 13:04:32.335337762` lines to float seconds (read as UTC, ns precision)."""
    try:
        lines = [line.strip() for line in path.read_text().splitlines() if line.strip()]
        ns = np.array([np.datetime64(line.replace(" ", "T"), "ns") for line in lines])
    except (OSError, ValueError) as exc:
        raise SlamError(f"{path}: not a KITTI timestamp file ({exc})") from exc
    return ns.astype("datetime64[ns]").astype(np.int64) * 1e-9


def scan_files(folder: Path) -> list[Path]:
    files = sorted(folder.glob("*.bin")) or sorted(folder.glob("*.bin.xz"))
    if not files:
        raise SlamError(f"{folder}: no KITTI scans (*.bin or *.bin.xz)")
    return files


def read_kitti_bin(path: Path) -> np.ndarray:
    """An N×4 float32 array (x, y, z, reflectance)."""
    try:
        raw = lzma.open(path).read() if path.suffix == ".xz" else path.read_bytes()
    except (OSError, lzma.LZMAError) as exc:
        raise SlamError(f"{path}: unreadable KITTI scan ({exc})") from exc
    if len(raw) % 16:
        raise SlamError(f"{path}: size {len(raw)} is not a whole number of KITTI points (16 bytes)")
    return np.frombuffer(raw, dtype=np.float32).reshape(-1, 4)


def azimuth_time(points: np.ndarray, period: float) -> np.ndarray:
    """Seconds since the sweep start for a clockwise sweep that starts and ends behind (-x)."""
    yaw = -np.arctan2(points[:, 1], points[:, 0])
    return 0.5 * (yaw / np.pi + 1.0) * period


def oxts_status(posmode: int) -> int:
    """OXTS GPS position mode to a NavSatStatus value (RTK float and integer are GBAS fixes)."""
    if posmode <= 2:
        return STATUS_NO_FIX
    if posmode == 3:
        return STATUS_FIX
    if posmode in (5, 6):
        return STATUS_GBAS_FIX
    return STATUS_SBAS_FIX


def oxts_records(line: str, stamp: float, where: str) -> tuple[GnssFix, ImuSample]:
    values = line.split()
    if len(values) != 30:
        raise SlamError(f"{where}: an OXTS record has 30 values, this one {len(values)}")
    v = np.array(values, dtype=np.float64)
    lat, lon, alt, roll, pitch, yaw = v[:6]
    sigma = float(v[23])
    fix = GnssFix(
        stamp=stamp,
        latitude=lat,
        longitude=lon,
        altitude=alt,
        status=oxts_status(int(v[27])),
        covariance=np.diag([sigma**2, sigma**2, (2 * sigma) ** 2]),
        covariance_type=COVARIANCE_TYPE_APPROXIMATED,
        frame_id="oxts",
        topic="oxts/gnss",
    )
    imu = ImuSample(
        stamp=stamp,
        angular_velocity=v[[17, 18, 19]].copy(),
        linear_acceleration=v[[11, 12, 13]].copy(),
        orientation=Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat(),
        frame_id="oxts",
        topic="oxts/imu",
    )
    return fix, imu


def find_kitti_root(path: Path) -> tuple[str, Path] | None:
    """('raw', drive folder) or ('odometry', sequence folder) if `path` is or holds one."""
    for candidate in [path, *sorted(path.glob("*_sync")), *sorted(path.glob("*/*_sync"))]:
        if (candidate / "velodyne_points").is_dir():
            return "raw", candidate
    if (path / "velodyne").is_dir() and (path / "times.txt").exists():
        return "odometry", path
    return None


class KittiSource:
    """Scans (and OXTS fixes and IMU samples, where present) of a KITTI raw drive or sequence."""

    def __init__(self, path: Path, config: InputConfig | None = None) -> None:
        found = find_kitti_root(Path(path))
        if found is None:
            raise SlamError(f"{path}: not a KITTI raw drive or odometry sequence")
        self.kind, self.path = found
        self.format = f"kitti-{self.kind}"
        self.config = config or InputConfig()
        self.stats = StreamStats()
        if self.kind == "raw":
            velo = self.path / "velodyne_points"
            folder = velo / "data" if (velo / "data").is_dir() else velo / "data_xz"
            self.files = scan_files(folder)
            start_file = velo / "timestamps_start.txt"
            if start_file.exists():
                self.starts = parse_kitti_timestamps(start_file)
            else:
                self.starts = (
                    parse_kitti_timestamps(velo / "timestamps.txt") - KITTI_SWEEP_PERIOD / 2
                )
            end_file = velo / "timestamps_end.txt"
            self.ends = (
                parse_kitti_timestamps(end_file)
                if end_file.exists()
                else self.starts + KITTI_SWEEP_PERIOD
            )
        else:
            self.files = scan_files(self.path / "velodyne")
            times = np.loadtxt(self.path / "times.txt", dtype=np.float64, ndmin=1)
            self.starts = times - KITTI_SWEEP_PERIOD / 2
            self.ends = times + KITTI_SWEEP_PERIOD / 2
        if len(self.starts) < len(self.files):
            raise SlamError(
                f"{self.path}: {len(self.files)} scans but {len(self.starts)} timestamps"
            )
        self.oxts_lines = self._oxts_lines()

    def __enter__(self) -> KittiSource:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def _oxts_lines(self) -> list[tuple[float, Path]]:
        oxts = self.path / "oxts"
        if self.kind != "raw" or not (oxts / "timestamps.txt").exists():
            return []
        stamps = parse_kitti_timestamps(oxts / "timestamps.txt")
        files = sorted((oxts / "data").glob("*.txt"))
        return [(float(stamps[int(f.stem)]), f) for f in files if int(f.stem) < len(stamps)]

    def topics(self) -> list[TopicInfo]:
        topics = [TopicInfo("velodyne_points", "kitti/velodyne", len(self.files))]
        if self.oxts_lines:
            topics.append(TopicInfo("oxts/gnss", "kitti/oxts", len(self.oxts_lines)))
            topics.append(TopicInfo("oxts/imu", "kitti/oxts", len(self.oxts_lines)))
        return topics

    def duration(self) -> float:
        return float(self.ends[len(self.files) - 1] - self.starts[0])

    def scan(self, index: int) -> Scan:
        data = read_kitti_bin(self.files[index])
        points = data[:, :3].astype(np.float64)
        start, end = float(self.starts[index]), float(self.ends[index])
        period = end - start if end > start else KITTI_SWEEP_PERIOD
        return Scan(
            stamp=start,
            points=points,
            frame_id="velodyne",
            intensity=data[:, 3].copy(),
            time=azimuth_time(points, period) if self.config.advanced.kitti_azimuth_time else None,
            sweep_start=start,
            topic="velodyne_points",
        )

    def _scans(self) -> Iterator[Record]:
        for index in range(len(self.files)):
            yield self.scan(index)

    def _oxts(self, kinds: set[str]) -> Iterator[Record]:
        for stamp, path in self.oxts_lines:
            fix, imu = oxts_records(path.read_text(), stamp, str(path))
            if "imu" in kinds:
                yield imu
            if "gnss" in kinds:
                yield fix

    def records(self, kinds: Iterable[RecordKind] = ALL_KINDS) -> Iterator[Record]:
        wanted = set(kinds)
        streams = [self._scans()] if "scan" in wanted else []
        if wanted & {"imu", "gnss"}:
            streams.append(self._oxts(wanted))
        for record in heapq.merge(*streams, key=lambda r: r.stamp):
            self.stats.count(type(record).__name__)
            yield record

    def ground_truth(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Odometry sequences: (stamps, N×4×4 poses of the left camera) from poses.txt, if any."""
        if self.kind != "odometry":
            return None
        for candidate in (
            self.path / "poses.txt",
            self.path.parent.parent / "poses" / f"{self.path.name}.txt",
        ):
            if candidate.exists():
                rows = np.loadtxt(candidate, dtype=np.float64, ndmin=2)
                poses = np.tile(np.eye(4), (len(rows), 1, 1))
                poses[:, :3, :] = rows.reshape(-1, 3, 4)
                return self.starts[: len(rows)] + KITTI_SWEEP_PERIOD / 2, poses
        return None
