"""Error metrics on associated, aligned trajectories: pure numpy (APE/RPE through evo's API)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.association import interpolate
from slam.geometry.trajectory import Trajectory


def statistics(values: np.ndarray) -> dict[str, float]:
    """mean, median, rmse, max, min, std and final value (NaN where empty)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return dict.fromkeys(
            ("mean", "median", "rmse", "max", "min", "std", "final", "count"), float("nan")
        ) | {"count": 0}
    return {
        "mean": float(v.mean()),
        "median": float(np.median(v)),
        "rmse": float(np.sqrt(np.mean(v**2))),
        "max": float(v.max()),
        "min": float(v.min()),
        "std": float(v.std()),
        "final": float(v[-1]),
        "count": int(v.size),
    }


@dataclass
class GlobalError:
    stamps: np.ndarray
    horizontal: np.ndarray  # m, per epoch
    full: np.ndarray  # m, 3D

    def summary(self) -> dict[str, dict[str, float]]:
        return {"horizontal": statistics(self.horizontal), "3d": statistics(self.full)}


def global_error(est: Trajectory, ref: Trajectory) -> GlobalError:
    """Position error of an associated and aligned estimate at every reference epoch."""
    d = est.positions - ref.positions
    return GlobalError(ref.stamps, np.linalg.norm(d[:, :2], axis=1), np.linalg.norm(d, axis=1))


def track_frames(ref: Trajectory, max_gap: float) -> Rotation:
    """Body frames of the reference: its orientations, or (for GNSS) x along the horizontal
    direction of travel, z up."""
    if ref.orientations is not None:
        return ref.orientations
    velocity = np.gradient(ref.positions, ref.stamps, axis=0)
    heading = np.arctan2(velocity[:, 1], velocity[:, 0])
    return Rotation.from_euler("z", heading[:, None])


@dataclass
class PerSecond:
    """Displacement error over windows of `delta` seconds, in the reference's frame at the start."""

    stamps: np.ndarray  # window starts
    along: np.ndarray
    cross: np.ndarray
    vertical: np.ndarray
    delta: float

    @property
    def total(self) -> np.ndarray:
        return np.sqrt(self.along**2 + self.cross**2 + self.vertical**2)

    def summary(self) -> dict[str, float]:
        def rmse(v: np.ndarray) -> float:
            return float(np.sqrt(np.mean(v**2))) if v.size else float("nan")

        return {
            "along": rmse(self.along),
            "cross": rmse(self.cross),
            "vertical": rmse(self.vertical),
            "total": rmse(self.total),
            "horizontal": rmse(np.hypot(self.along, self.cross)),
            "pairs": int(self.along.size),
            "delta_s": self.delta,
        }


def per_second(
    est: Trajectory, ref: Trajectory, delta: float = 1.0, max_gap: float = 0.25
) -> PerSecond:
    """For every reference epoch t with an epoch at t + delta (within 1% of delta, or by
    interpolation within `max_gap`): the estimated minus the reference displacement, in the
    reference body frame at t (x along track, y across, z up).

    `est` must be associated with `ref` (same stamps) and may be aligned or not: a constant
    offset cancels, a rotation does not.
    """
    t0 = ref.stamps
    ref_end, ok_ref = interpolate(ref, t0 + delta, max_gap)
    est_full = Trajectory(ref.stamps, est.positions, est.orientations)
    est_end, ok_est = interpolate(est_full, t0 + delta, max_gap)
    ok = ok_ref & ok_est
    idx = np.flatnonzero(ok)
    pos_ref_end = np.full((len(t0), 3), np.nan)
    pos_est_end = np.full((len(t0), 3), np.nan)
    pos_ref_end[ok_ref] = ref_end.positions
    pos_est_end[ok_est] = est_end.positions
    d_ref = pos_ref_end[idx] - ref.positions[idx]
    d_est = pos_est_end[idx] - est.positions[idx]
    frames = track_frames(ref, max_gap)[idx]
    e = frames.inv().apply(d_est - d_ref)
    return PerSecond(t0[idx], e[:, 0], e[:, 1], e[:, 2], delta)
