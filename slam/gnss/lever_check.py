"""A set-up check on gnss.lever_arm: does the antenna sit where the configured lever arm puts it?

A lever arm off by `d` (in the LiDAR frame) moves the fixes by `R d` from the antenna the
trajectory predicts, with `R` the LiDAR's orientation at the fix: a shift that turns with the
heading. On a straight drive it is a constant offset, indistinguishable from where the map sits;
where the heading varies (U-turns, spot turns) it is not, and `d` can be fitted.

The fit uses the odometry, placed in the map frame, not the solved trajectory: with a wrong lever
arm the graph bends the trajectory toward the fixes at every turn, and the residuals left after
the solve are a fraction of the error. The odometry is unbent but drifts; a slowly varying offset
(piecewise linear in time) takes its drift and the map's placement, and leaves the
heading-dependent part to `d`. The vertical component needs roll or pitch to vary and is usually
not identifiable: each axis is fitted only where the data decide it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import sparse

from slam.gnss.fixes import GnssMeasurement
from slam.graph.placement import antenna_positions

OFFSET_KNOT_SECONDS = 30.0  # s between the knots of the offset that takes the odometry's drift
MIN_HEADING_SPAN = 90.0  # degrees of heading change before a lever arm can be told
MAX_SIGMA = 0.03  # m: an axis whose correction is less certain than this is not identifiable
REPORTED_CORRECTION = 0.1  # m: a correction this large ...
REPORTED_SIGMAS = 5.0  # ... and this many of its standard deviations makes the lever arm wrong
MIN_FIXES = 10
AXES = "xyz"


@dataclass
class LeverCheck:
    """The fixes' verdict on gnss.lever_arm."""

    configured: np.ndarray  # (3,) m, the antenna in the LiDAR frame
    verdict: str  # "fits", "does not fit", "not identifiable", "too few fixes"
    fixes: int = 0
    heading_span: float = 0.0  # degrees the heading ranged over at the fixes
    correction: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m, 0 where not fitted
    sigma: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))  # m, inf: not fitted
    heading_residual: float = 0.0  # m RMS: the part of the residuals the correction explains

    @property
    def identified(self) -> np.ndarray:
        return np.isfinite(self.sigma)

    @property
    def fitting(self) -> np.ndarray:
        return self.configured + self.correction

    def summary(self) -> dict[str, Any]:
        return {
            "configured": self.configured.tolist(),
            "verdict": self.verdict,
            "fixes": self.fixes,
            "heading_span_degrees": self.heading_span,
            "fitted": [
                float(v) if ok else None
                for v, ok in zip(self.fitting, self.identified, strict=True)
            ],
            "sigma": [
                float(s) if ok else None for s, ok in zip(self.sigma, self.identified, strict=True)
            ],
            "identifiable": [AXES[i] for i in np.flatnonzero(self.identified)],
            "heading_residual": self.heading_residual,
        }

    def warnings(self) -> list[str]:
        if self.verdict != "does not fit":
            return []
        fitting = _format(self.fitting)
        return [
            f"gnss.lever_arm {_format(self.configured)} does not fit the fixes: they fit "
            f"{fitting} (heading-dependent residuals of {self.heading_residual:.2f} m); "
            f"set gnss.lever_arm: {fitting}"
        ]


def _format(vector: np.ndarray) -> str:
    """[-0.3, 0, 0.6], as a config file writes it (centimetres)."""
    return "[" + ", ".join(f"{round(float(v), 2) + 0.0:g}" for v in vector) + "]"


def _orientations(poses: np.ndarray, measurements: Sequence[GnssMeasurement]) -> np.ndarray:
    """(M, 3, 3): how the antenna moves with the lever arm at each fix, blended between the two
    nodes around it as the GNSS factor blends their antenna positions."""
    i = np.array([m.index for m in measurements])
    j = np.minimum(i + 1, poses.shape[0] - 1)
    a = np.array([m.alpha for m in measurements])[:, None, None]
    return (1 - a) * poses[i, :3, :3] + a * poses[j, :3, :3]


def _offset_basis(stamps: np.ndarray) -> np.ndarray:
    """(M, K) hat functions in time with knots OFFSET_KNOT_SECONDS apart: a piecewise-linear
    offset, one value per knot; knots no fix leans on are left out."""
    span = stamps[-1] - stamps[0]
    knots = np.linspace(stamps[0], stamps[-1], max(2, int(np.ceil(span / OFFSET_KNOT_SECONDS)) + 1))
    basis = np.stack([np.interp(stamps, knots, row) for row in np.eye(len(knots))], axis=1)
    return basis[:, basis.max(axis=0) > 0.05]


def _heading_span(rotations: np.ndarray) -> float:
    """Degrees between the extreme headings of the LiDAR's x axis (unwrapped along the drive)."""
    yaw = np.unwrap(np.arctan2(rotations[:, 1, 0], rotations[:, 0, 0]))
    return float(np.degrees(yaw.max() - yaw.min()))


@dataclass
class _Fit:
    correction: np.ndarray  # (len(axes),)
    information: np.ndarray  # (len(axes), len(axes)), unscaled
    covariance: np.ndarray  # (len(axes), len(axes)), inf where the information is singular
    explained: float  # m RMS of the correction's heading-dependent part


def _fit(residuals: np.ndarray, rotations: np.ndarray, basis: np.ndarray, axes: list[int]) -> _Fit:
    """Least squares on residual ≈ offset(t) + R d_axes, solved as the offset's fit and then `d`'s
    on what the offset leaves (the offset is sparse: an hour of fixes stays cheap). The covariance
    comes from the fit's own scatter, inflated for its correlation from fix to fix (odometry drift
    and receiver errors are slow)."""
    m = basis.shape[0]
    offset = sparse.kron(sparse.csr_matrix(basis), sparse.identity(3), format="csr")
    lever = rotations[:, :, axes].reshape(3 * m, len(axes))
    b = residuals.reshape(-1)
    inverse = np.linalg.pinv((offset.T @ offset).toarray())
    projected = lever - offset @ (inverse @ (offset.T @ lever))
    rest = b - offset @ (inverse @ (offset.T @ b))
    information = projected.T @ projected
    correction = np.linalg.lstsq(information, projected.T @ rest, rcond=None)[0]
    left = (rest - projected @ correction).reshape(m, 3)
    dof = max(3 * m - offset.shape[1] - len(axes), 1)
    variance = float(np.sum(left**2)) / dof
    lag = np.sum(left[1:] * left[:-1]) / max(float(np.sum(left**2)), 1e-12)
    rho = float(np.clip(lag, 0.0, 0.99))
    variance *= (1 + rho) / (1 - rho)
    explained = float(np.sqrt(np.mean((projected @ correction).reshape(m, 3) ** 2) * 3))
    eigenvalues = np.linalg.eigvalsh(information)
    if eigenvalues.min() <= 1e-9 * max(eigenvalues.max(), 1e-12):
        covariance = np.full((len(axes), len(axes)), np.inf)
    else:
        covariance = np.linalg.inv(information) * variance
    return _Fit(correction, information, covariance, explained)


def check_lever_arm(
    odometry: np.ndarray, measurements: Sequence[GnssMeasurement], configured: np.ndarray
) -> LeverCheck:
    """The fixes' verdict on `configured`; `odometry`: (N, 4, 4) LiDAR poses before the graph, in
    the frame of the fixes' ENU; `measurements`: the fixes the graph used."""
    configured = np.asarray(configured, dtype=np.float64)
    if len(measurements) < MIN_FIXES:
        return LeverCheck(configured, "too few fixes", len(measurements))
    rotations = _orientations(odometry, measurements)
    span = _heading_span(rotations)
    out = LeverCheck(configured, "not identifiable", len(measurements), span)
    if span < MIN_HEADING_SPAN:
        return out
    enu = np.array([m.enu for m in measurements])
    residuals = enu - antenna_positions(odometry, configured, measurements)
    basis = _offset_basis(np.array([m.stamp for m in measurements]))
    axes = [0, 1, 2]
    while axes:  # the least certain axis left out until the others are certain
        fit = _fit(residuals, rotations, basis, axes)
        sigma = np.sqrt(np.diag(fit.covariance))
        if np.all(np.isfinite(sigma)):
            worst = int(np.argmax(sigma))
            if sigma[worst] <= MAX_SIGMA:
                break
        else:  # singular: the axis the offset leaves least of
            worst = int(np.argmin(np.diag(fit.information)))
        axes.pop(worst)
    if not axes:
        return out
    out.correction[axes] = fit.correction
    out.sigma[axes] = sigma
    out.heading_residual = fit.explained
    size = float(np.linalg.norm(fit.correction))
    along = fit.correction / size if size > 0 else np.zeros(len(axes))
    size_sigma = float(np.sqrt(along @ fit.covariance @ along))
    wrong = size > REPORTED_CORRECTION and size > REPORTED_SIGMAS * size_sigma
    out.verdict = "does not fit" if wrong else "fits"
    return out
