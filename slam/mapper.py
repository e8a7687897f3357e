"""The mapper: a stream of scans (and IMU, GNSS) in, an optimized trajectory and submaps out.

One pass over the input registers every scan (after the pre-filters) and grows the submaps; the
reading and the submaps run on threads of their own (slam/io/prefetch.py,
slam/graph/submap_thread.py), so that the three share the cores. The graph is built and solved
at the end, as an offline mapper can afford. Given a `spill` folder, the closed submaps are kept
there rather than in memory.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable, Iterator
from functools import partial
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from frontends.base import subset_scan
from frontends.chain import FilterChain
from slam.config import SlamConfig
from slam.config.input import IDENTITY_ROTATION
from slam.gnss.dropout import GnssDropout
from slam.gnss.lever_check import check_lever_arm
from slam.graph.solve import FrontEnd, MapperResult, solve
from slam.graph.submap_spill import spill_submap
from slam.graph.submap_thread import SubmapThread
from slam.graph.submaps import SubmapBuilder
from slam.imu.preintegration import ImuTrack
from slam.imu.setup_check import SetupCheck, check_setup
from slam.imu.time_offset import apply_imu_time_offset
from slam.io.gravity import attach_gravity
from slam.io.imu_screen import require_imu, skip_nonfinite_imu
from slam.io.prefetch import Prefetch
from slam.io.records import GnssFix, ImuSample, Record, Scan
from slam.io.scan_gaps import scan_gaps
from slam.io.source import Source
from slam.odometry.imu_prediction import ImuMotionPrediction
from slam.odometry.registration import Odometry, OdometryStep
from slam.odometry.scan_usability import RangeSpan, too_few_scans
from slam.peak_memory import peak_rss_mb

FIRST_SCAN_REALIGNED_AFTER = 10  # scans: scan 0 is aligned again on the map they have built
PACE_PARTS = 10  # the drive's scans in this many parts for the time per scan of each
SCANS_AHEAD = 2  # scans (with the records before each) read on a thread ahead of the pass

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
        # the pass's wall time by what it waited on: reading the next record (on its own
        # thread), filtering, registering, and handing the scans to the submaps' thread
        self.seconds: dict[str, float] = {
            "read": 0.0,
            "filter": 0.0,
            "odometry": 0.0,
            "submaps": 0.0,
        }
        # s per scan in each PACE_PARTS-th of the last pass: "wall" clock, and "cpu" (every
        # thread's), which the machine's other work leaves as it is
        self.pace: dict[str, list[float]] = {}

    def run(
        self,
        source: Source,
        progress: Callable[[int, int], None] | None = None,
        loop_progress: Callable[[int, int], None] | None = None,
        spill: Path | None = None,
    ) -> MapperResult:
        """Map `source`; `progress(done, total)` follows the scans, `loop_progress` the loop
        closure candidates verified after the first solve; the closed submaps are written into
        `spill` where it is given (it must outlive the result's use of them)."""
        front = self.front_end(source, progress, self.config.gnss.enabled, spill)
        return self.back_end(front, loop_progress)

    def back_end(
        self, front: FrontEnd, loop_progress: Callable[[int, int], None] | None = None
    ) -> MapperResult:
        """The graph over the pass's front end: the source may be closed by now, and should be,
        as a long bag's index is large."""
        after_pass = front.peak_mb
        result = solve(front, self.config, self.dropout, loop_progress)
        result.pace = self.pace
        result.peak_mb = {"pass": after_pass, **result.peak_mb}
        if result.gnss is not None:
            lever = self.config.gnss.lever_arm or (0.0, 0.0, 0.0)
            result.lever = check_lever_arm(result.odometry, result.gnss.measurements, lever)
        result.seconds = {**self.seconds, **result.seconds}
        return result

    def front_end(
        self,
        source: Source,
        progress: Callable[[int, int], None] | None = None,
        read_gnss: bool = True,
        spill: Path | None = None,
    ) -> FrontEnd:
        """The streaming pass alone: filtered, registered scans, submaps and the raw GNSS and IMU,
        everything the back end needs and nothing that depends on the GNSS config (so a study can
        keep it and solve again for another GNSS scenario)."""
        keep = None if spill is None else partial(spill_submap, folder=spill)
        submaps = SubmapThread(SubmapBuilder(self.config.submaps.advanced, keep))
        front = _FrontEndPass(self.config, self.seconds, submaps)
        fixes: list[GnssFix] = []
        counts = {
            "scans": 0,
            "points": 0,
            "points_kept": 0,
            "empty_scans": 0,
            "out_of_range_scans": 0,
            "out_of_order_scans": 0,
            "imu_samples": 0,
            "imu_bad_samples": 0,
        }
        kinds = ["scan", "imu"] + (["gnss"] if read_gnss else [])
        total = _scan_total(source)
        records = _scans_up_to(
            attach_gravity(
                apply_imu_time_offset(
                    skip_nonfinite_imu(source.records(kinds), counts),
                    self.config.input.advanced.imu_time_offset,
                ),
                self.config.input,
            ),
            self.config.input.max_scans,
        )
        pending: Scan | None = None  # held until the IMU has passed its end (read on)
        first: Scan | None = None  # the first with gravity, unfiltered: the ground check's
        with submaps, Prefetch(_by_scan(records), SCANS_AHEAD) as ahead:
            clock = time.perf_counter()
            for record in itertools.chain.from_iterable(ahead):
                self.seconds["read"] += time.perf_counter() - clock
                if isinstance(record, GnssFix):
                    fixes.append(record)
                elif isinstance(record, ImuSample):
                    front.imu.add(record)
                elif isinstance(record, Scan):
                    if first is None or (first.gravity is None and record.gravity is not None):
                        first = record
                    scan = self._filtered(record, counts)
                    if scan is not None:
                        if pending is not None:
                            front.register(pending, counts)
                        pending = scan
                        if progress is not None:
                            progress(len(front.stamps), total)
                clock = time.perf_counter()
            if pending is not None:
                front.register(pending, counts)
                if progress is not None:
                    progress(len(front.stamps), total)
            if len(front.stamps) - counts["out_of_range_scans"] < 2:
                raise too_few_scans(
                    source.path,
                    counts,
                    front.out_of_range,
                    self.config.odometry,
                    self.chain is not None,
                )
            require_imu(counts, self.config, source.path, front.stamps, front.imu)
            counts.update(scan_gaps(front.stamps, self.config.input.advanced.sweep_period))
            counts["nodes"] = len(front.stamps)
            counts["late_records"] = source.stats.late
            counts["bad_time_scans"] = source.stats.bad_time_scans
            front_end = front.finish(fixes, counts)
        self.pace = {
            "wall": seconds_per_scan(front.clock, PACE_PARTS),
            "cpu": seconds_per_scan(front.cpu, PACE_PARTS),
        }
        t0 = time.perf_counter()
        front_end.setup = self._setup_check(front_end, first)
        self.seconds["setup_checks"] = time.perf_counter() - t0
        front_end.seconds = dict(self.seconds)
        front_end.source_format = source.format
        front_end.peak_mb = peak_rss_mb()
        return front_end

    def _setup_check(self, front: FrontEnd, first: Scan | None) -> SetupCheck | None:
        """The IMU set-up checks on the registered rotations; None without IMU samples."""
        if front.imu is None or len(front.imu) < 2:
            return None
        return check_setup(
            front.stamps,
            front.odometry,
            front.imu.stamps,
            front.imu.gyro,
            front.imu.accel,
            first.gravity if first is not None else None,
            first.points if first is not None else None,
            Rotation.from_quat(self.config.input.imu_rotation or IDENTITY_ROTATION),
            self.config.input.advanced.imu_time_offset,
            None if front.gravity is None else front.odometry[0, :3, :3] @ front.gravity,
        )

    def _filtered(self, scan: Scan, counts: dict[str, int]) -> Scan | None:
        counts["scans"] += 1
        counts["points"] += len(scan)
        if self.chain is not None:
            t0 = time.perf_counter()
            scan = subset_scan(scan, self.chain(scan))
            self.seconds["filter"] += time.perf_counter() - t0
        counts["points_kept"] += len(scan)
        if len(scan) < self.config.odometry.advanced.min_points:
            counts["empty_scans"] += 1
            return None
        return scan


class _FrontEndPass:
    """Registers scans in order (the IMU predicting each step where it covers it) and grows
    the submaps."""

    def __init__(
        self,
        config: SlamConfig,
        seconds: dict[str, float],
        submaps: SubmapThread,
    ) -> None:
        self.config = config
        self.seconds = seconds
        self.odometry = Odometry(config.odometry, config.input.advanced.sweep_period)
        self.submaps = submaps
        self.clock = [time.perf_counter()]  # when the pass began, then when each scan was done
        self.cpu = [time.process_time()]  # the same in the process's CPU time
        self.imu = ImuTrack()
        self.prediction = ImuMotionPrediction(self.imu, config)
        self.stamps: list[float] = []
        self.poses: list[np.ndarray] = []
        self.hessians: list[np.ndarray | None] = []
        self.gravity: np.ndarray | None = None
        self.predicted = 0
        self.out_of_range = RangeSpan()  # what the scans without points in range hold
        self._held: list[OdometryStep] = []  # registered, not yet in a submap

    def _release(self) -> None:
        """The held scans into the submaps, with their poses as they stand."""
        first = len(self.stamps) - len(self._held)
        for k, step in enumerate(self._held, start=first):
            self.submaps.add(k, self.poses[k], step.points, step.intensity)
        self._held = []

    def register(self, scan: Scan, counts: dict[str, int]) -> None:
        stamp = self.odometry.pose_stamp(scan)
        if self.stamps and stamp <= self.stamps[-1]:
            counts["out_of_order_scans"] += 1  # later than the reorder window: skipped
            return
        t0 = time.perf_counter()
        step = self.odometry.register(
            scan, self._predicted(stamp), len(self.stamps) == 1, self._turning(stamp)
        )
        t1 = time.perf_counter()
        if not len(step.points):  # registered by the motion alone
            counts["out_of_range_scans"] += 1
            self.out_of_range.add(scan.points)
        if not self.stamps:
            self.gravity = scan.gravity
            self.prediction.level(scan.gravity, step.stamp)
        if self.stamps and len(self.imu):
            self.prediction.update(self.stamps[-1], step.stamp, self.poses[-1], step.pose)
        self.stamps.append(step.stamp)
        self.poses.append(step.pose)
        self.hessians.append(step.hessian)
        self._held.append(step)
        if len(self.stamps) == FIRST_SCAN_REALIGNED_AFTER:
            self.poses[0] = self.odometry.realigned_first(self.poses[0])
            self._release()
        elif len(self.stamps) > FIRST_SCAN_REALIGNED_AFTER:
            self._release()
        self.seconds["odometry"] += t1 - t0
        self.seconds["submaps"] += time.perf_counter() - t1
        self.clock.append(time.perf_counter())
        self.cpu.append(time.process_time())

    def _turning(self, stamp: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """The gyro's rotations within the sweep, for deskewing, where the IMU covers it."""
        if not self.config.odometry.advanced.imu_deskew or not self.stamps or not len(self.imu):
            return None
        return self.prediction.turning(stamp)

    def _predicted(self, stamp: float) -> np.ndarray | None:
        """The IMU's motion since the last scan; for the first step only its rotation (no
        velocity is known yet: the odometry leaves the translation to the scan)."""
        if not self.config.odometry.advanced.imu_prediction or not self.stamps or not len(self.imu):
            return None
        last_step, last_dt = None, 0.0
        if len(self.stamps) >= 2:
            last_step = np.linalg.inv(self.poses[-2]) @ self.poses[-1]
            last_dt = self.stamps[-1] - self.stamps[-2]
        motion = self.prediction.predict(self.stamps[-1], stamp, self.poses[-1], last_step, last_dt)
        self.predicted += motion is not None
        return motion

    def finish(self, fixes: list[GnssFix], counts: dict[str, int]) -> FrontEnd:
        t0 = time.perf_counter()
        self._release()
        submaps = self.submaps.finish()
        self.seconds["submaps"] += time.perf_counter() - t0
        counts["imu_predicted_scans"] = self.predicted
        counts["kiss_icp_jumps"] = self.odometry.jumps
        return FrontEnd(
            np.array(self.stamps), np.stack(self.poses), self.hessians, submaps,
            fixes, self.gravity, self.imu if len(self.imu) else None, counts,
        )  # fmt: skip


def seconds_per_scan(clock: list[float], parts: int) -> list[float]:
    """The mean time per scan (reading, filtering and registering it) in each of `parts` equal
    runs of the scans, from `clock` (the start, then the end of each scan): whether the pass
    slows as the drive grows."""
    if len(clock) < parts + 1:
        return []
    bounds = np.linspace(0, len(clock) - 1, parts + 1).round().astype(int)
    times = np.asarray(clock)
    return [
        float((times[b] - times[a]) / (b - a)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
    ]


def _scans_up_to(records: Iterable[Record], limit: int | None) -> Iterator[Record]:
    """The records before the scan after the first `limit` (all of them for None): reading
    stops there, as the pass does."""
    scans = 0
    for record in records:
        if isinstance(record, Scan):
            if scans == limit:
                return
            scans += 1
        yield record


def _by_scan(records: Iterable[Record]) -> Iterator[list[Record]]:
    """The records in runs that each end with a scan (but perhaps the last): the unit read
    ahead, so that the lead is counted in scans, whatever the IMU's rate."""
    run: list[Record] = []
    for record in records:
        run.append(record)
        if isinstance(record, Scan):
            yield run
            run = []
    if run:
        yield run


def _scan_total(source: Source) -> int:
    """Scans the input holds, for the progress bar (a KITTI folder's first stream is its scans)."""
    resolve = getattr(source, "resolve_topic", None)
    name = resolve("scan") if resolve is not None else source.topics()[0].name
    return next((t.count for t in source.topics() if t.name == name), 0)
