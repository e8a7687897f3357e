"""The mapper: a stream of scans (and IMU, GNSS) in, an optimized trajectory and submaps out.

One pass over the input registers every scan (after the pre-filters) and grows the submaps; the
graph is built and solved at the end, as an offline mapper can afford.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from frontends.base import subset_scan
from frontends.chain import FilterChain
from slam.backend import FrontEnd, MapperResult, solve
from slam.config import SlamConfig
from slam.errors import SlamError
from slam.gnss_dropout import GnssDropout
from slam.imu_factors import ImuTrack
from slam.io.gravity import attach_gravity
from slam.io.records import GnssFix, ImuSample, Scan
from slam.io.source import Source
from slam.odometry import Odometry
from slam.submaps import SubmapBuilder

__all__ = ["Mapper", "MapperResult"]


class Mapper:
    def __init__(
        self,
        config: SlamConfig,
        chain: FilterChain | None = None,
        dropout: GnssDropout | None = None,
    ) -> None:
        self.config = config
        self.chain = chain
        self.dropout = dropout
        self.seconds: dict[str, float] = {
            "read": 0.0,
            "filter": 0.0,
            "odometry": 0.0,
            "submaps": 0.0,
        }

    def run(
        self, source: Source, progress: Callable[[int, int], None] | None = None
    ) -> MapperResult:
        odometry = Odometry(self.config.odometry, self.config.input.sweep_period)
        submaps = SubmapBuilder(self.config.submaps)
        stamps: list[float] = []
        poses: list[np.ndarray] = []
        hessians: list[np.ndarray | None] = []
        fixes: list[GnssFix] = []
        imu = ImuTrack()
        first_gravity: np.ndarray | None = None
        counts = {
            "scans": 0,
            "points": 0,
            "points_kept": 0,
            "empty_scans": 0,
            "out_of_order_scans": 0,
        }
        kinds = ["scan", "imu"] + (["gnss"] if self.config.gnss.enabled else [])
        total = _scan_total(source)
        records = attach_gravity(source.records(kinds), self.config.input)
        clock = time.perf_counter()
        for record in records:
            now = time.perf_counter()
            self.seconds["read"] += now - clock
            if isinstance(record, GnssFix):
                fixes.append(record)
            elif isinstance(record, ImuSample):
                imu.add(record)
            elif isinstance(record, Scan):
                if counts["scans"] == self.config.input.max_scans:
                    break
                scan = self._filtered(record, counts)
                if scan is not None and stamps and odometry.pose_stamp(scan) <= stamps[-1]:
                    counts["out_of_order_scans"] += 1  # later than the reorder window: skipped
                    scan = None
                if scan is None:
                    clock = time.perf_counter()
                    continue
                t0 = time.perf_counter()
                step = odometry.register(scan)
                t1 = time.perf_counter()
                if not stamps:
                    first_gravity = scan.gravity
                submaps.add(len(stamps), step.pose, step.points, step.intensity)
                stamps.append(step.stamp)
                poses.append(step.pose)
                hessians.append(step.hessian)
                self.seconds["odometry"] += t1 - t0
                self.seconds["submaps"] += time.perf_counter() - t1
                if progress is not None:
                    progress(len(stamps), total)
            clock = time.perf_counter()
        if len(stamps) < 2:
            raise SlamError(f"{source.path}: fewer than two usable scans ({counts['scans']} read)")
        counts["nodes"] = len(stamps)
        counts["late_records"] = source.stats.late
        front = FrontEnd(
            np.array(stamps), np.stack(poses), hessians, submaps.finish(), fixes, first_gravity,
            imu if len(imu) else None, counts,
        )  # fmt: skip
        result = solve(front, self.config, self.dropout)
        result.seconds = {**self.seconds, **result.seconds}
        return result

    def _filtered(self, scan: Scan, counts: dict[str, int]) -> Scan | None:
        counts["scans"] += 1
        counts["points"] += len(scan)
        if self.chain is not None:
            t0 = time.perf_counter()
            scan = subset_scan(scan, self.chain(scan))
            self.seconds["filter"] += time.perf_counter() - t0
        counts["points_kept"] += len(scan)
        if len(scan) < 100:
            counts["empty_scans"] += 1
            return None
        return scan


def _scan_total(source: Source) -> int:
    """Scans the input holds, for the progress bar (a KITTI folder's first stream is its scans)."""
    resolve = getattr(source, "resolve_topic", None)
    name = resolve("scan") if resolve is not None else source.topics()[0].name
    return next((t.count for t in source.topics() if t.name == name), 0)
