"""Which IMU rotation makes the accelerometer agree with the registered motion: the check that
sees a mounting turned about the vertical, which gravity alone cannot.

Over a span of time the LiDAR's registered velocity changes by the accelerometer's specific
force, turned into the odometry frame by the registered orientation at each sample, plus gravity
times the span: dv = sum(R_wl(t) R f(t) dt) + g T, with R the IMU-to-LiDAR rotation. The
registered translation follows the scan geometry even when a wrong rotation misleads the
registered rotation's roll and pitch, and a zero-turn mower's stops, starts and spins on a slope
turn the specific force through every horizontal direction of its frame. So each candidate R
(the 24 axis-aligned mountings and the configured one) is scored by how well it explains the
velocity changes of spans of WINDOW seconds, with gravity (the odometry frame's tilt is the
configured rotation's guess) and the accelerometer's bias fitted for it by least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from slam.geometry.axis_rotations import AXIS_ALIGNED

WINDOW = 1.0  # s: velocity changes of a stop or a start, long against the registration's jitter
MIN_WINDOWS = 20
MAX_BIAS = 1.0  # m/s^2: ten times a MEMS accelerometer's
MAX_LEVELLING = 45.0  # degrees: how far the configured rotation's levelling may be off


@dataclass
class VelocityChanges:
    """Per pair of consecutive spans: the change of the registered mean velocity (odometry
    frame) and the sums that turn a candidate rotation, a gravity and a bias into the change the
    accelerometer predicts. Mean velocities over spans (position differences) hold exactly
    however fast the mast bounces; their change is the acceleration weighted by a triangle
    rising over the first span and falling over the second."""

    dv: np.ndarray  # (K, 3) m/s
    weight: np.ndarray  # (K,) s: the triangle's integral, gravity's factor
    force: np.ndarray  # (K, 3, 3, 3): sum over samples of w R_wl[a, b] f[c] dt
    turn: np.ndarray  # (K, 3, 3): sum over samples of w R_wl dt
    centre: np.ndarray  # (K,) the scan at the boundary between the pair's spans


@dataclass
class AccelFit:
    """The candidate that fits best and the misfits (m/s per pair of spans, RMS) of it, of the
    configured rotation and of the next best candidate."""

    rotation: Rotation
    residual: float
    configured_residual: float
    runner_up_residual: float
    windows: int
    residuals: np.ndarray  # (24,) every axis-aligned mounting's, in AXIS_ALIGNED's order


def velocity_changes(
    stamps: np.ndarray,
    poses: np.ndarray,
    imu_stamps: np.ndarray,
    accel: np.ndarray,
    window: float = WINDOW,
) -> VelocityChanges:
    """Consecutive spans of about `window` seconds between scans, inside the IMU's coverage;
    `poses` (N, 4, 4) are the LiDAR's in the odometry frame at `stamps`. One span at a time, so
    that an hour of samples is never held as a (samples, 27) array."""
    stamps = np.asarray(stamps, dtype=np.float64)
    step = max(1, int(round(window / float(np.median(np.diff(stamps))))))
    bounds = np.arange(0, len(stamps), step)
    bounds = bounds[(stamps[bounds] >= imu_stamps[0]) & (stamps[bounds] < imu_stamps[-1])]
    spans = max(len(bounds) - 1, 0)
    rising, falling = np.zeros((2, spans, 36))  # per span: force (27) and turn (9) sums
    orientation = Slerp(stamps, Rotation.from_matrix(poses[:, :3, :3]))
    edges = stamps[bounds]
    force = 0.5 * (accel[:-1] + accel[1:])  # over each sample interval: the trapezoid rule
    for j in range(spans):
        lo, hi = np.searchsorted(imu_stamps, edges[j : j + 2])
        dt = np.diff(imu_stamps[lo : hi + 1])
        middle = np.clip(imu_stamps[lo:hi] + 0.5 * dt, edges[j], edges[j + 1])
        turned = orientation(middle).as_matrix() * dt[:, None, None]
        sums = np.concatenate(
            [
                np.einsum("nab,nc->nabc", turned, force[lo:hi]).reshape(-1, 27),
                turned.reshape(-1, 9),
            ],
            axis=1,
        )
        up = (middle - edges[j]) / (edges[j + 1] - edges[j])
        rising[j], falling[j] = up @ sums, (1.0 - up) @ sums
    pairs = rising[:-1] + falling[1:]
    durations = np.diff(edges)
    mean_velocity = np.diff(poses[bounds, :3, 3], axis=0) / durations[:, None]
    return VelocityChanges(
        dv=np.diff(mean_velocity, axis=0).reshape(-1, 3),
        weight=0.5 * (durations[:-1] + durations[1:]),
        force=pairs[:, :27].reshape(-1, 3, 3, 3),
        turn=pairs[:, 27:].reshape(-1, 3, 3),
        centre=bounds[1:-1],
    )


def misfit(changes: VelocityChanges, rotation: Rotation) -> tuple[float, np.ndarray]:
    """RMS (m/s) of the velocity changes `rotation` leaves unexplained, and the gravity (odometry
    frame) fitted with a bias for it. A bias beyond MAX_BIAS is gravity that the rotation put in
    the wrong place, not a bias: the fit is then made without one."""
    r = rotation.as_matrix()
    target = (changes.dv - np.einsum("kabc,bc->ka", changes.force, r)).reshape(-1)
    k = len(changes.dv)
    design = np.zeros((k, 3, 6))
    design[:, :, :3] = np.eye(3) * changes.weight[:, None, None]  # gravity
    design[:, :, 3:] = changes.turn @ r  # the bias, in the IMU frame
    design = design.reshape(-1, 6)
    solution, *_ = np.linalg.lstsq(design, target, rcond=None)
    if np.linalg.norm(solution[3:]) > MAX_BIAS:
        design = design[:, :3]
        solution, *_ = np.linalg.lstsq(design, target, rcond=None)
    residual = (target - design @ solution).reshape(k, 3)
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))), solution[:3]


def fit_accel_rotation(
    changes: VelocityChanges, configured: Rotation, down: np.ndarray | None = None
) -> AccelFit | None:
    """The axis-aligned mounting that explains the velocity changes best; None with fewer than
    MIN_WINDOWS spans. `down`: gravity's direction in the odometry frame as the configured
    rotation levelled it; a mounting whose gravity lies more than MAX_LEVELLING from it turns
    the tilt, which the ground under the first scan judges, and is not chosen here (on level
    ground, a mounting upside down with its gravity fitted upwards explains a drive as well)."""
    if len(changes.dv) < MIN_WINDOWS:
        return None
    fits = [misfit(changes, candidate) for candidate in AXIS_ALIGNED]
    residuals = np.array([residual for residual, _ in fits])
    ranked = residuals.copy()
    if down is not None:
        gravity = np.array([g for _, g in fits])
        cosine = gravity @ down / np.maximum(np.linalg.norm(gravity, axis=1), 1e-9)
        ranked[cosine < np.cos(np.radians(MAX_LEVELLING))] = np.inf
    order = np.argsort(ranked)
    return AccelFit(
        rotation=AXIS_ALIGNED[int(order[0])],
        residual=float(residuals[order[0]]),
        configured_residual=misfit(changes, configured)[0],
        runner_up_residual=float(ranked[order[1]]),
        windows=len(changes.dv),
        residuals=residuals,
    )
