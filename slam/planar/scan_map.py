"""LaserScan returns into the map frame, each from the pose at its own beam's time:
x + r·cos(θ + α), y + r·sin(θ + α), with (x, y, θ) the odometry interpolated at the beam and
the scanner's mounting offset applied. Scans are gathered into chunks and projected together."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from slam.io.scan_decoding import LaserRays
from slam.planar.track import PlanarTrack, compose


@dataclass
class ScanMap:
    """Every return in the map frame (float32) and the position it was seen from."""

    points: np.ndarray  # (N, 2)
    origins: np.ndarray  # (N, 2)
    counts: dict[str, int] = field(default_factory=dict)


def project_scans(
    scans: Iterable[LaserRays],
    track: PlanarTrack,
    laser_pose: np.ndarray | None = None,
    max_gap: float = 0.5,
    chunk_rays: int = 200_000,
) -> ScanMap:
    """Project a stream of scans; beams outside the track, or in a gap of more than `max_gap`
    seconds between its poses, are dropped and counted."""
    laser_pose = np.zeros(3) if laser_pose is None else np.asarray(laser_pose, np.float64)
    counts = {
        "scans": 0,
        "beams": 0,
        "valid": 0,
        "nan": 0,
        "inf": 0,
        "below_range_min": 0,
        "above_range_max": 0,
        "outside_odometry": 0,
    }
    points: list[np.ndarray] = []
    origins: list[np.ndarray] = []
    pending: list[LaserRays] = []
    pending_rays = 0

    def flush() -> None:
        nonlocal pending_rays
        if not pending:
            return
        t = np.concatenate([s.stamp + s.offsets for s in pending])
        angle = np.concatenate([s.angles for s in pending])
        r = np.concatenate([s.ranges for s in pending])
        inside = track.covers(t, max_gap)
        counts["outside_odometry"] += int((~inside).sum())
        sensor = compose(track.pose_at(t[inside]), laser_pose)
        heading = sensor[:, 2] + angle[inside]
        hit = sensor[:, :2] + r[inside, None] * np.column_stack([np.cos(heading), np.sin(heading)])
        points.append(hit.astype(np.float32))
        origins.append(sensor[:, :2].astype(np.float32))
        pending.clear()
        pending_rays = 0

    for scan in scans:
        counts["scans"] += 1
        counts["valid"] += len(scan.ranges)
        counts["beams"] += len(scan.ranges) + sum(scan.dropped.values())
        for reason, n in scan.dropped.items():
            counts[reason] += n
        pending.append(scan)
        pending_rays += len(scan.ranges)
        if pending_rays >= chunk_rays:
            flush()
    flush()
    empty = np.zeros((0, 2), np.float32)
    return ScanMap(
        np.concatenate(points) if points else empty,
        np.concatenate(origins) if origins else empty,
        counts,
    )
