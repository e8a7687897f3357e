"""The back end: from the front end's registered scans to an optimized trajectory.

The odometry is levelled by gravity and, where GNSS allows, turned into ENU; the graph gets the
odometry steps (weighted by what each scan's geometry constrains), the IMU, the GNSS fixes, and
is solved; loop closures found on that solution are added and the graph is solved again, each
closure the solution contradicts dropped in turn (slam/loops/consistency.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slam.config import SlamConfig
from slam.gnss.dropout import GnssDropout
from slam.gnss.fixes import GnssSelection, select_fixes
from slam.gnss.lever_check import LeverCheck
from slam.graph.placement import enu_alignment, level_transform
from slam.graph.pose_graph import PoseGraph, Solution
from slam.graph.submaps import Submap
from slam.imu.gravity_in_graph import GravityInGraph, add_gravity
from slam.imu.in_graph import ImuInGraph, add_imu
from slam.imu.preintegration import STANDARD_GRAVITY, ImuTrack
from slam.imu.setup_check import SetupCheck
from slam.io.records import GnssFix
from slam.loops.consistency import solve_with_closures
from slam.loops.place_recognition import place_matches
from slam.loops.search import LoopSearch, search_loops
from slam.odometry.degeneracy import Degeneracy, degeneracy_weighted_information
from slam.odometry.registration import step_sigmas
from slam.peak_memory import peak_rss_mb

NESTED_SECONDS = ("solve", "closure_solve")  # timings within "graph" and "loops", not beside them


@dataclass
class FrontEnd:
    """What the streaming pass leaves for the back end."""

    stamps: np.ndarray  # (N,)
    odometry: np.ndarray  # (N, 4, 4) sensor to odometry frame
    hessians: list[np.ndarray | None]  # per scan, over sensor-frame perturbations
    submaps: list[Submap]
    fixes: list[GnssFix]
    gravity: np.ndarray | None  # unit gravity in the first scan's frame
    imu: ImuTrack | None
    counts: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)  # per front-end stage
    source_format: str = ""  # the input's format, for the run report
    filter_report: list[dict[str, Any]] = field(default_factory=list)  # per pre-filter
    setup: SetupCheck | None = None  # the IMU set-up checks, where there is an IMU
    peak_mb: float = 0.0  # the process's peak resident memory at the pass's end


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
    degeneracy: list[Degeneracy | None]  # per odometry step (index 0: none)
    loops: LoopSearch | None
    imu: ImuInGraph | None
    counts: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    setup: SetupCheck | None = None
    gravity: GravityInGraph | None = None  # the tilt factors, where there is an IMU
    lever: LeverCheck | None = None  # the fixes' check of gnss.lever_arm, where GNSS was read
    pace: dict[str, list[float]] = field(default_factory=dict)  # s/scan per tenth: wall, cpu
    peak_mb: dict[str, float] = field(default_factory=dict)  # peak RSS at the end of each stage

    @property
    def origin(self) -> tuple[float, float, float] | None:
        return None if self.gnss is None or self.frame != "enu" else self.gnss.origin


def solve(
    front: FrontEnd,
    config: SlamConfig,
    dropout: GnssDropout | None = None,
    loop_progress: Callable[[int, int], None] | None = None,
) -> MapperResult:
    """Place, build and optimize the graph; `seconds` gets the time it took as "graph" (of it
    the solve alone as "solve"), the loop search's as "loops" (of it the solve with the closures
    as "closure_solve")."""
    t0 = time.perf_counter()
    lever = np.asarray(config.gnss.lever_arm or (0.0, 0.0, 0.0), dtype=np.float64)
    placed = level_transform(front.gravity) @ front.odometry
    selection = None
    if config.gnss.enabled and front.fixes:
        selection = select_fixes(front.fixes, front.stamps, config.gnss, dropout)
    to_enu = None
    if selection is not None and selection.measurements:
        to_enu = enu_alignment(
            placed, lever, selection.measurements, config.gnss.advanced.heading_distance
        )
    frame = "odom"
    if to_enu is not None:
        placed = to_enu @ placed
        frame = "enu"
    graph = PoseGraph(config.graph)
    for pose in placed:
        graph.add_node(pose)
    has_imu = front.imu is not None and len(front.imu) >= 2
    with_imu = config.imu.enabled and has_imu
    degeneracy = _add_odometry(graph, front, config)
    imu = add_imu(graph, front.imu, front.stamps, placed, config) if with_imu else None
    gravity = None
    if has_imu and not with_imu and config.imu.advanced.gravity_factors:
        gravity = add_gravity(graph, front.imu, front.stamps, placed, config)
    tilt_free = with_imu or gravity is not None
    graph.add_prior(0, placed[0], _prior_sigmas(config, frame, tilt_free))
    if frame == "enu":
        for m in selection.measurements:
            graph.add_gnss(m, lever, config.gnss)
    t1 = time.perf_counter()
    solution = graph.optimize()
    seconds = {"graph": time.perf_counter() - t0, "solve": time.perf_counter() - t1}
    peak_mb = {"solve": peak_rss_mb()}
    loops = None
    if config.loops.enabled and len(front.submaps) >= 3:
        t0 = time.perf_counter()
        place = (
            place_matches(front.submaps, config.loops.advanced)
            if config.loops.place_recognition
            else None
        )
        loops = search_loops(
            front.submaps,
            solution.poses,
            travelled(solution.poses),
            front.stamps,
            graph.relative_covariance(solution, [s.anchor for s in front.submaps]),
            config.loops.advanced,
            config.odometry.advanced,
            loop_progress,
            place,
        )
        if loops.accepted:
            t1 = time.perf_counter()
            solution = solve_with_closures(graph, solution, loops, config.loops.advanced)
            seconds["closure_solve"] = time.perf_counter() - t1
        seconds["loops"] = time.perf_counter() - t0
        peak_mb["loops"] = peak_rss_mb()
    if selection is not None and frame != "enu" and selection.measurements:
        selection.reasons["unused: no heading from the fixes"] = selection.reasons.pop("used")
        selection.measurements = []
    return MapperResult(
        front.stamps,
        solution.poses,
        placed,
        front.submaps,
        frame,
        selection,
        graph,
        solution,
        degeneracy,
        loops,
        imu,
        front.counts,
        seconds,
        front.setup,
        gravity=gravity,
        peak_mb=peak_mb,
    )


def travelled(poses: np.ndarray) -> np.ndarray:
    """Cumulative path length (m) at each node."""
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    return np.r_[0.0, np.cumsum(steps)]


def _prior_sigmas(config: SlamConfig, frame: str, tilt_free: bool) -> np.ndarray:
    """The first pose's prior. Its tilt comes from the mean specific force at the start, which
    carries the accelerometer's bias (0.1 m/s^2 tilts it by 0.6 deg); IMU or gravity factors
    tell bias from tilt once the vehicle turns, so with them the tilt is held only as firmly as
    that bias."""
    g = config.graph.advanced
    if frame == "enu":  # heading and position from the fixes
        return np.array(
            [g.gnss_prior_sigma_tilt] * 2
            + [g.gnss_prior_sigma_yaw]
            + [g.gnss_prior_sigma_translation] * 3
        )
    tilt = g.prior_sigma_rotation
    if tilt_free:
        tilt = max(tilt, config.imu.advanced.accel_bias_sigma / STANDARD_GRAVITY)
    return np.array([tilt] * 2 + [g.prior_sigma_rotation] + [g.prior_sigma_translation] * 3)


def _add_odometry(graph: PoseGraph, front: FrontEnd, config: SlamConfig) -> list[Degeneracy | None]:
    """Between-factors for the odometry steps; each step's information shaped by its scan's
    Hessian where the refinement gave one."""
    c = config.odometry.advanced
    degeneracy: list[Degeneracy | None] = [None]
    for i in range(1, len(front.stamps)):
        relative = np.linalg.inv(front.odometry[i - 1]) @ front.odometry[i]
        sigmas = step_sigmas(relative, c)
        hessian = front.hessians[i]
        if hessian is None:
            information, measure = np.diag(1.0 / sigmas**2), None
        else:
            information, measure = degeneracy_weighted_information(
                hessian, sigmas, c.degeneracy_threshold, c.degeneracy_min_weight
            )
        degeneracy.append(measure)
        graph.add_odometry(i - 1, i, relative, information)
    return degeneracy
