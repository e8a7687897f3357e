"""Scan-matching odometry: KISS-ICP with deskew from per-point times, refined against a map of
voxel Gaussians, stamped at the instant its pose describes.

Two stages: KISS-ICP (coarse voxels, robust to a poor guess) gives each step; the Gaussian map
(slam/odometry/gaussian_map.py) then aligns the deskewed sweep precisely, leaning on thin structure rather
than foliage. The refined motion feeds back into KISS-ICP as its prediction and deskew motion.

Each sweep is deskewed (slam/odometry/deskew.py, on the true time scale: KISS-ICP's own rescales the times
of whatever points a filter left to the whole step) to the time of its latest point, and the pose
estimated at that instant, so our pose stamp is `sweep_start + max(time)`, not `header.stamp`
(which marks the start of an Ouster sweep): stamping with `header.stamp` would put the whole
trajectory ~0.1 s late.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from kiss_icp.config import KISSConfig

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.geometry.so3 import so3_log
from slam.geometry.voxel_hash import first_in_voxel
from slam.io.records import Scan
from slam.odometry.coarse_icp import CoarseIcp
from slam.odometry.degeneracy import local_hessian, per_point
from slam.odometry.deskew import deskew, deskew_turned
from slam.odometry.forward_axis import ForwardAxis
from slam.odometry.gaussian_map import GaussianMap, MotionPrior

_RANGE_MARGIN = 2.0  # m: more than deskewing moves a point


@dataclass
class OdometryStep:
    """One registered scan: the sensor pose (odometry frame) at `stamp`, and the sweep deskewed
    into the sensor frame at that instant."""

    stamp: float
    pose: np.ndarray  # 4x4, sensor to odometry frame
    points: np.ndarray  # (N, 3) deskewed, sensor frame at `stamp`
    intensity: np.ndarray | None
    hessian: np.ndarray | None = None  # 6x6 over sensor-frame perturbations, from the refinement


def kiss_config(config: OdometryConfig) -> KISSConfig:
    """KISS-ICP's own config. Range cropping is ours (so deskewed points keep their intensity);
    KISS-ICP gets a range a little wider, so that it drops nothing and keeps the point order.
    (Its adaptive threshold scales rotation error by max_range, so that must stay realistic.)"""
    kiss = KISSConfig()
    kiss.data.max_range = config.max_range + _RANGE_MARGIN
    kiss.data.min_range = 0.0
    kiss.data.deskew = config.deskew
    kiss.mapping.voxel_size = config.effective_voxel_size()
    kiss.mapping.max_points_per_voxel = config.advanced.max_points_per_voxel
    kiss.adaptive_threshold.initial_threshold = config.advanced.initial_threshold
    kiss.adaptive_threshold.min_motion_th = config.advanced.min_motion
    kiss.registration.max_num_threads = config.advanced.threads
    return kiss


class Odometry:
    """Registers scans one after another; `pose_stamp` says which instant each pose describes."""

    def __init__(self, config: OdometryConfig, sweep_period: float = 0.1) -> None:
        self.config = config
        self.sweep_period = sweep_period
        self.coarse = CoarseIcp(kiss_config(config))
        knobs = config.advanced
        self.gaussians = GaussianMap(knobs.refine_voxel, knobs.refine_radius)
        self.pose = np.eye(4)
        self._step = np.eye(4)
        self.steps = 0
        self.forward = ForwardAxis(knobs.forward_axis, knobs.wheel_origin)
        self._last_stamp: float | None = None  # the previous pose's instant
        self.jumps = 0  # scans whose KISS-ICP step was replaced by the prediction
        self._first_sample: np.ndarray | None = None  # scan 0's refinement sample, sensor frame

    def pose_stamp(self, scan: Scan) -> float:
        """The instant the registered pose describes: the latest point when points are timed
        (the sweep is deskewed to it), else the middle of the sweep."""
        if scan.time is not None and scan.time.size and self.config.deskew:
            return float(scan.sweep_start + scan.time.max())
        return float(scan.sweep_start + 0.5 * self.sweep_period)

    def register(
        self,
        scan: Scan,
        prediction: np.ndarray | None = None,
        rotation_only: bool = False,
        turning: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> OdometryStep:
        """Register the next scan; `prediction` (the IMU's motion since the last scan, in the
        sensor frame) replaces the constant-velocity guess, for matching and deskewing.
        `rotation_only`: only its rotation is known (the first step: no velocity yet), so the
        refinement is held to the gyro's rotation and its translation is left to the scan.
        `turning`: the gyro's rotations from instants (bag clock) into the frame at the pose's
        instant, which deskew each point's rotation instead of the constant twist."""
        points, intensity, times = self._cropped(scan)
        if points.shape[0] < self.config.advanced.min_points:  # nothing to match: keep moving
            self.pose = self.pose @ self._step
            self.coarse.carry(self._step)
            self.steps += 1
            self._last_stamp = self.pose_stamp(scan)
            return OdometryStep(self._last_stamp, self.pose.copy(), np.zeros((0, 3)), None)
        stamp = self.pose_stamp(scan)
        guess = self._guess(prediction)
        motion = guess if guess is not None else self.coarse.motion
        timed = times is not None and self.config.deskew and np.ptp(times) > 0
        if timed and self._last_stamp is not None and stamp > self._last_stamp:
            # ours, on the true time scale (slam/odometry/deskew.py); KISS-ICP gets no times and so
            # leaves the points as they are
            start = float(scan.sweep_start)
            reference, duration = stamp - start, stamp - self._last_stamp
            if turning is None:
                points = deskew(points, times, reference, duration, motion)
            else:
                points = deskew_turned(
                    points, times, reference, duration, motion, lambda t: turning(t + start)
                )
        self._last_stamp = stamp
        match = self.coarse.match(points, motion)
        deskewed = match.frame
        if deskewed.shape[0] != points.shape[0]:  # a point deskewed onto the origin
            intensity = None
        kiss = match.pose
        previous = self.pose
        step = np.linalg.inv(self.coarse.pose) @ kiss  # KISS-ICP's step
        if guess is not None and self._jumped(step, guess, rotation_only):
            step = guess  # the refinement starts from the prediction instead
            kiss = match.guess  # and KISS-ICP takes the scan in there, not where it slipped to
            self.jumps += 1
        self.coarse.keep(match, kiss)
        self.pose = previous @ step
        hessian = None
        c = self.config.advanced
        if c.refine:
            sample = _at_most(deskewed, c.refine_sample, c.refine_points)
            if not len(self.gaussians):
                self._first_sample = sample
            else:
                alignment = self.gaussians.align(
                    sample,
                    self.pose,
                    c.refine_iterations,
                    c.refine_kernel,
                    self._motion_prior(previous, guess, rotation_only),
                )
                self.pose = alignment.pose
                hessian = local_hessian(per_point(alignment.information, alignment.used), self.pose)
            dense = _at_most(deskewed, c.refine_map_sample, 4 * c.refine_points)
            self.gaussians.insert(dense @ self.pose[:3, :3].T + self.pose[:3, 3], self.pose[:3, 3])
            self._step = np.linalg.inv(previous) @ self.pose
            self.forward.observe(self._step)
        self.steps += 1
        return OdometryStep(stamp, self.pose.copy(), deskewed, intensity, hessian)

    def realigned_first(self, first_pose: np.ndarray) -> np.ndarray:
        """Scan 0's pose aligned again, against the map the scans after it have built: the first
        steps match a map of one sweep, so on swaying vegetation scan 0 sits centimetres and a
        few tenths of a degree off the rest, and a known start pose (scan 0's) tilts the whole
        trajectory by that much."""
        if self._first_sample is None or not len(self.gaussians):
            return first_pose
        c = self.config.advanced
        return self.gaussians.align(
            self._first_sample, first_pose, c.refine_iterations, c.refine_kernel
        ).pose

    def _jumped(self, step: np.ndarray, guess: np.ndarray, rotation_only: bool) -> bool:
        """Whether KISS-ICP's step left the predicted one by more than jump_sigmas of the
        motion prior. Its coarse matching slips along a row now and then; the refinement usually
        pulls the pose back, but on a thin cloud (panel_pole at a row end) a slip of metres made
        it match the wrong voxels and run off by tens of metres."""
        c = self.config.advanced
        if c.motion_prior_translation is None:
            return False
        off = np.linalg.inv(guess) @ step
        angle = float(np.linalg.norm(so3_log(np.ascontiguousarray(off[:3, :3]))))
        slipped = np.linalg.norm(off[:3, 3]) > c.jump_sigmas * c.motion_prior_translation
        return bool(
            (slipped and not rotation_only) or angle > c.jump_sigmas * c.motion_prior_rotation
        )

    def _guess(self, prediction: np.ndarray | None) -> np.ndarray | None:
        """The motion since the last scan for matching, deskewing and the motion prior: the
        IMU's, else the refined constant velocity once known (None: KISS-ICP's own), moving
        only forward where the vehicle is held to its wheels."""
        if prediction is None and not (self.config.advanced.refine and self.steps >= 2):
            return None
        motion = prediction if prediction is not None else self._step
        return self.forward.along(motion) if self.config.advanced.nonholonomic else motion

    def _motion_prior(
        self, previous: np.ndarray, guess: np.ndarray | None, rotation_only: bool
    ) -> MotionPrior | None:
        """The pose the guessed motion predicts, once it is known (its translation free where
        only the rotation is; firmer sideways and up where the vehicle is held to its wheels)."""
        c = self.config.advanced
        if c.motion_prior_translation is None or guess is None:
            return None
        pose = previous @ guess
        if rotation_only:
            return MotionPrior(pose, c.motion_prior_rotation, np.inf)
        chord = self.forward.chord(guess) if c.nonholonomic else None
        if chord is None or c.motion_prior_lateral is None:
            return MotionPrior(pose, c.motion_prior_rotation, c.motion_prior_translation)
        lateral = min(c.motion_prior_lateral, c.motion_prior_translation)
        return MotionPrior(
            pose,
            c.motion_prior_rotation,
            c.motion_prior_translation,
            lateral,
            previous[:3, :3] @ chord,
        )

    def _cropped(self, scan: Scan) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        points = np.ascontiguousarray(scan.points, np.float64)
        kept, keep = _in_range(points, self.config.min_range**2, self.config.max_range**2)
        intensity = None if scan.intensity is None else scan.intensity[keep]
        return kept, intensity, None if scan.time is None else scan.time[keep]


@numba.njit(cache=True, nogil=True)
def _in_range(points, low2, high2):  # pragma: no cover - compiled
    """The points whose squared range lies in [low2, high2], and their indices (one pass, no
    temporaries: a fraction of the time numpy's masks and gathers took on a 64-beam sweep)."""
    out = np.empty(points.shape[0], np.int64)
    kept = np.empty_like(points)
    m = 0
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        if low2 <= x**2 + y**2 + z**2 <= high2:
            kept[m, 0], kept[m, 1], kept[m, 2] = x, y, z
            out[m] = i
            m += 1
    return kept[:m], out[:m]


def _at_most(points: np.ndarray, spacing: float, most: int) -> np.ndarray:
    """One point per `spacing` cell, thinned evenly to at most `most` (a 128-beam sweep in a city
    holds many times the cells of a 64-beam one in a field)."""
    keep = first_in_voxel(points, spacing)
    if keep.size > most:  # evenly spaced picks: no jump in count as a scene grows
        keep = keep[np.linspace(0, keep.size - 1, most).astype(np.int64)]
    return points[keep]


def step_sigmas(relative: np.ndarray, config: OdometryAdvanced) -> np.ndarray:
    """Per-axis standard deviations (rotation rad x3, translation m x3, GTSAM's Pose3 order) of
    one odometry step: a floor plus a part proportional to the motion."""
    distance = float(np.linalg.norm(relative[:3, 3]))
    angle = float(np.arccos(np.clip((np.trace(relative[:3, :3]) - 1) / 2, -1.0, 1.0)))
    rot = config.sigma_rotation + config.sigma_rotation_per_rad * angle
    trans = config.sigma_translation + config.sigma_translation_per_m * distance
    return np.array([rot, rot, rot, trans, trans, trans])
