"""The mapper: a stream of scans (and IMU, GNSS) in, an optimized trajectory and submaps out.

One pass over the input registers every scan (after the pre-filters) and grows the submaps; the
graph is built and solved at the end, as an offline mapper can afford.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from frontends.base import subset_scan
from frontends.chain import FilterChain
from slam.config import SlamConfig
from slam.errors import SlamError
from slam.gnss_dropout import GnssDropout
from slam.gnss_factors import GnssSelection, select_fixes
from slam.graph import PoseGraph, Solution
from slam.io.gravity import attach_gravity
from slam.io.records import GnssFix, Scan
from slam.io.source import Source
from slam.odometry import Odometry, step_sigmas
from slam.placement import enu_alignment, level_transform
from slam.submaps import Submap, SubmapBuilder


@dataclass
class MapperResult:
    stamps: np.ndarray  # (N,) the instant each pose describes
    poses: np.ndarray  # (N, 4, 4) optimized, sensor to map frame
    odometry: np.ndarray  # (N, 4, 4) before the graph, in the same frame
    submaps: list[Submap]
    frame: str  # "enu" when GNSS placed the map, else "odom" (first pose, levelled)
    gnss: GnssSelection | None
    graph: PoseGraph
    solution: Solution
    counts: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def origin(self) -> tuple[float, float, float] | None:
        return None if self.gnss is None or self.frame != "enu" else self.gnss.origin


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
        self.lever = np.asarray(config.gnss.lever_arm or (0.0, 0.0, 0.0), dtype=np.float64)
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
        fixes: list[GnssFix] = []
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
                self.seconds["odometry"] += t1 - t0
                self.seconds["submaps"] += time.perf_counter() - t1
                if progress is not None:
                    progress(len(stamps), total)
            clock = time.perf_counter()
        if len(stamps) < 2:
            raise SlamError(f"{source.path}: fewer than two usable scans ({counts['scans']} read)")
        counts["nodes"] = len(stamps)
        counts["late_records"] = source.stats.late
        return self._solve(
            np.array(stamps), np.stack(poses), fixes, first_gravity, submaps.finish(), counts
        )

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

    def _solve(
        self,
        stamps: np.ndarray,
        odometry: np.ndarray,
        fixes: list[GnssFix],
        gravity: np.ndarray | None,
        submaps: list[Submap],
        counts: dict[str, int],
    ) -> MapperResult:
        t0 = time.perf_counter()
        placed = level_transform(gravity) @ odometry
        selection = None
        if self.config.gnss.enabled and fixes:
            selection = select_fixes(fixes, stamps, self.config.gnss, self.dropout)
        to_enu = None
        if selection is not None and selection.measurements:
            to_enu = enu_alignment(
                placed, self.lever, selection.measurements, self.config.gnss.heading_distance
            )
        frame = "odom"
        if to_enu is not None:
            placed = to_enu @ placed
            frame = "enu"
        graph = PoseGraph(self.config.graph)
        for pose in placed:
            graph.add_node(pose)
        g = self.config.graph
        if frame == "enu":
            prior = (
                [g.gnss_prior_sigma_tilt] * 2
                + [g.gnss_prior_sigma_yaw]
                + [g.gnss_prior_sigma_translation] * 3
            )
        else:
            prior = [g.prior_sigma_rotation] * 3 + [g.prior_sigma_translation] * 3
        graph.add_prior(0, placed[0], np.array(prior))
        for i in range(1, len(placed)):
            relative = np.linalg.inv(odometry[i - 1]) @ odometry[i]
            graph.add_odometry(i - 1, i, relative, step_sigmas(relative, self.config.odometry))
        if frame == "enu":
            for m in selection.measurements:
                graph.add_gnss(m, self.lever, self.config.gnss)
        solution = graph.optimize()
        self.seconds["graph"] = time.perf_counter() - t0
        if selection is not None and frame != "enu" and selection.measurements:
            selection.reasons["unused: no heading from the fixes"] = selection.reasons.pop("used")
            selection.measurements = []
        return MapperResult(
            stamps,
            solution.poses,
            placed,
            submaps,
            frame,
            selection,
            graph,
            solution,
            counts,
            dict(self.seconds),
        )


def _scan_total(source: Source) -> int:
    """Scans the input holds, for the progress bar (a KITTI folder's first stream is its scans)."""
    resolve = getattr(source, "resolve_topic", None)
    name = resolve("scan") if resolve is not None else source.topics()[0].name
    return next((t.count for t in source.topics() if t.name == name), 0)
