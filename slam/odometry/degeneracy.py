"""How well a registration constrains each direction of the pose, and the odometry information
that follows from it.

A scan in a solar row constrains the pose across the row (panels, poles) and in height (ground)
far better than along it. The Gauss-Newton Hessian of the scan-to-map alignment says so; whitened
by the calibrated step sigmas and taken per point (so that the sample count does not matter), its
eigenvalues compare each direction with a well-constrained one. Directions below `threshold` get proportionally less weight in the odometry factor, so that
the IMU, GNSS and loop closures decide them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def adjoint(pose: np.ndarray) -> np.ndarray:
    """Ad(T) in GTSAM's (rotation, translation) tangent order: a left perturbation equals
    Ad(T) times a right one."""
    r, t = pose[:3, :3], pose[:3, 3]
    skew = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    ad = np.zeros((6, 6))
    ad[:3, :3] = r
    ad[3:, 3:] = r
    ad[3:, :3] = skew @ r
    return ad


def per_point(information: np.ndarray, used: int) -> np.ndarray:
    """An alignment's information per point it used: the sum grows with
    odometry.advanced.refine_points, and a fixed threshold on it would call a direction degenerate
    at one sample count and firm at another."""
    return information / max(used, 1)


def local_hessian(map_hessian: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A Hessian over map-frame (left) perturbations of `pose`, expressed over perturbations in
    the sensor's own frame (right, GTSAM's Pose3 convention)."""
    ad = adjoint(pose)
    return ad.T @ map_hessian @ ad


@dataclass(frozen=True)
class Degeneracy:
    """The whitened Hessian's weakest direction: `smallest` < threshold means degenerate."""

    # whitened eigenvalue per refined point (see `odometry.advanced.degeneracy_threshold`)
    smallest: float
    direction: np.ndarray  # (6,) unit eigenvector, rotation then translation, sensor frame
    weakest_weight: float  # the weight its direction got in the odometry factor (1 = full)


def degeneracy_weighted_information(
    hessian: np.ndarray, sigmas: np.ndarray, threshold: float, min_weight: float
) -> tuple[np.ndarray, Degeneracy]:
    """Odometry information: the calibrated diagonal where the scan constrains the pose, scaled
    down by eigenvalue/threshold (at least `min_weight`) along the directions it does not.

    `hessian` is over sensor-frame perturbations (`local_hessian`); `sigmas` the step's
    calibrated standard deviations, so that whitening makes directions of both kinds comparable.
    """
    s = np.asarray(sigmas, dtype=np.float64)
    whitened = s[:, None] * hessian * s[None, :]
    values, vectors = np.linalg.eigh(0.5 * (whitened + whitened.T))
    weights = np.clip(values / threshold, min_weight, 1.0)
    shaped = (vectors * weights) @ vectors.T
    information = shaped / s[:, None] / s[None, :]
    return information, Degeneracy(float(values[0]), vectors[:, 0].copy(), float(weights[0]))


def degeneracy_summary(measures: list[Degeneracy | None], threshold: float) -> dict:
    """Per-scan smallest whitened eigenvalue, its direction and weight (JSON-ready; null where
    the scan had no Hessian), and how many scans fell below the threshold."""
    smallest = [None if m is None else float(f"{m.smallest:.4g}") for m in measures]
    known = [m for m in measures if m is not None]
    values = np.array([m.smallest for m in known]) if known else np.zeros(0)
    axes = ("roll", "pitch", "yaw", "x", "y", "z")
    weakest = [axes[int(np.argmax(np.abs(m.direction)))] for m in known if m.smallest < threshold]
    return {
        "threshold": threshold,
        "scans_measured": len(known),
        "degenerate_scans": int((values < threshold).sum()),
        "smallest_eigenvalue": {
            "min": float(values.min()) if values.size else None,
            "median": float(np.median(values)) if values.size else None,
        },
        "degenerate_axis_counts": {a: weakest.count(a) for a in axes if a in weakest},
        "per_scan": {
            "smallest_eigenvalue": smallest,
            "weight": [None if m is None else round(m.weakest_weight, 4) for m in measures],
            "direction": [
                None if m is None else np.round(m.direction, 3).tolist() for m in measures
            ],
        },
    }
