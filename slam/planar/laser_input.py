"""Where 2D scans come from: a bag's LaserScan topic (streamed), nav_msgs/Odometry, and the CSV
files that the YDLIDAR software exports (angle in degrees, distance in millimetres)."""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from slam.errors import SlamError
from slam.io.bag_source import LASERSCAN, BagSource
from slam.io.scan_decoding import LaserRays, laser_rays
from slam.io.stamps import stamp_to_sec
from slam.planar.track import PlanarTrack

ODOMETRY = "nav_msgs/msg/Odometry"
CSV_SUFFIXES = (".csv", ".txt", ".tsv")


def is_csv(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in CSV_SUFFIXES


def bag_laser_scans(source: BagSource, topic: str | None) -> Iterator[LaserRays]:
    """The LaserScan messages of an open bag, in bag order."""
    name = source.find_topic((LASERSCAN,), topic, "--scan")
    for msg in source.messages(name):
        yield laser_rays(msg, f"{source.path}: topic '{name}'")


def bag_odometry(source: BagSource, topic: str | None) -> PlanarTrack:
    """Every nav_msgs/Odometry pose of a topic (x, y and the yaw of its orientation)."""
    name = source.find_topic((ODOMETRY,), topic, "--odom")
    stamps, xs, ys, quats = [], [], [], []
    for msg in source.messages(name):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        stamps.append(stamp_to_sec(msg.header.stamp))
        xs.append(p.x)
        ys.append(p.y)
        quats.append((q.x, q.y, q.z, q.w))
    if len(stamps) < 2:
        raise SlamError(f"{source.path}: topic '{name}' has {len(stamps)} odometry messages")
    quat = np.asarray(quats, dtype=np.float64)
    norm = np.linalg.norm(quat, axis=1)
    bad = ~np.isfinite(np.column_stack([stamps, xs, ys, quat])).all(axis=1) | (norm < 1e-6)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise SlamError(
            f"{source.path}: topic '{name}': {bad.sum()} of {len(bad)} odometry messages have a "
            f"NaN or inf pose or a zero quaternion, the first is message {first} "
            f"(stamp {stamps[first]:.3f})"
        )
    yaw = Rotation.from_quat(quat / norm[:, None]).as_euler("ZYX")[:, 0]
    return PlanarTrack(np.array(stamps), np.array(xs), np.array(ys), yaw)


def read_laser_csv(path: Path) -> tuple[np.ndarray, np.ndarray, int]:
    """Angles (radians) and ranges (m) of a YDLIDAR export, and how many (0, 0) returns (zero
    distance) were dropped. A header row may name the columns (angle..., distance/range...);
    without one the first two columns are angle and distance."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise SlamError(f"{path}: not a readable scan file ({exc})") from exc
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise SlamError(f"{path}: no rows")
    try:
        dialect = csv.Sniffer().sniff(lines[0], delimiters=",;\t ")
        delimiter = dialect.delimiter
    except csv.Error:
        delimiter = ","
    rows = [[c.strip() for c in r if c.strip()] for r in csv.reader(lines, delimiter=delimiter)]
    angle_col, dist_col = 0, 1
    if not is_numeric_row(rows[0]):
        header = [h.lower() for h in rows[0]]
        angle_col = _column(header, ("angle", "theta", "deg"), path)
        dist_col = _column(header, ("distance", "dist", "range", "mm"), path)
        rows = rows[1:]
    try:
        data = np.array([[float(r[angle_col]), float(r[dist_col])] for r in rows], dtype=np.float64)
    except (ValueError, IndexError) as exc:
        raise SlamError(f"{path}: a row is not angle and distance numbers ({exc})") from exc
    if data.size == 0:
        raise SlamError(f"{path}: no rows")
    keep = np.isfinite(data).all(axis=1) & (data[:, 1] > 0)
    return np.deg2rad(data[keep, 0]), data[keep, 1] / 1000.0, int((~keep).sum())


def write_laser_csv(path: Path, points: np.ndarray) -> None:
    """Points (N, 2) in the scanner's frame as the YDLIDAR software exports a scan: a header,
    then angle in degrees and distance in millimetres per row (what `read_laser_csv` reads)."""
    angle = np.degrees(np.arctan2(points[:, 1], points[:, 0]))
    dist = np.linalg.norm(points, axis=1) * 1000.0
    rows = "".join(f"{a:.4f},{d:.2f}\n" for a, d in zip(angle, dist, strict=True))
    path.write_text("angle,distance\n" + rows)


def is_numeric_row(row: list[str]) -> bool:
    """Whether every cell of a CSV row is a number (not a header)."""
    try:
        [float(c) for c in row]
    except ValueError:
        return False
    return bool(row)


def _column(header: list[str], names: tuple[str, ...], path: Path) -> int:
    for i, h in enumerate(header):
        if any(n in h for n in names):
            return i
    raise SlamError(f"{path}: no {names[0]} column in the header ({', '.join(header)})")


def scans_from(paths: list[Path], topic: str | None) -> Iterator[tuple[str, np.ndarray]]:
    """(name, points (N, 2) in the scanner frame) per scan: one per CSV file, one per LaserScan
    message of a bag."""
    for path in paths:
        if not path.exists():
            raise SlamError(f"{path}: no such file or directory")
        if is_csv(path):
            angles, ranges, _ = read_laser_csv(path)
            yield path.name, np.column_stack([ranges * np.cos(angles), ranges * np.sin(angles)])
            continue
        with BagSource([path]) as source:
            for k, rays in enumerate(bag_laser_scans(source, topic)):
                yield f"{path.name}#{k}", rays.points()
