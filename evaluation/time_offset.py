"""The constant clock offset between an estimate and its reference, where the drive shows it.

After an alignment, a time shift is seen only where it is not a rigid motion: on a straight
drive at constant speed it moves the estimate along its own line, which the alignment's
translation absorbs, so the offset cannot be told. The estimate comes with its uncertainty
from the part of the velocity that the alignment cannot absorb (speed changes, turns; all of
it without alignment), and is refused when that uncertainty is too large.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.association import interpolate
from slam.geometry.alignment import AlignMode, umeyama, yaw_translation
from slam.geometry.trajectory import Trajectory

MAX_STD = 0.03  # s: a larger 1-sigma and the offset is refused (a header stamp is 0.1 s off)
MIN_RESIDUAL = 0.01  # m: positions are not known better than this, whatever the fit says
VELOCITY_SPAN = 0.5  # s each side of an epoch for the estimate's velocity (smooth, not noise)

Solver = Callable[[np.ndarray, np.ndarray], tuple[Rotation, np.ndarray]]


@dataclass
class OffsetEstimate:
    """`offset` (s) to add to the estimate's stamps, 0 when refused; `std` its 1-sigma."""

    offset: float
    std: float
    refused: str | None = None  # why the drive cannot tell the offset

    def summary(self) -> dict:
        return {"std_s": self.std, "refused": self.refused}


def _solver(mode: AlignMode) -> tuple[Solver | None, tuple[np.ndarray, ...]]:
    """The alignment the offset is judged after, and the axes it may rotate about. A start
    pose is as good as a 4-DoF alignment at absorbing a shift."""
    if mode == "none":
        return None, ()
    if mode == "se3":
        return umeyama, tuple(np.eye(3))
    return yaw_translation, (np.array([0.0, 0.0, 1.0]),)


def _information(
    positions: np.ndarray, velocity: np.ndarray, axes: tuple[np.ndarray, ...], translate: bool
) -> float:
    """Sum of squares (m^2/s^2) of the velocity that no small change of the alignment mimics:
    a shift dt moves epoch i by -v_i dt, a change of alignment by dT + dw x p_i."""
    centred = positions - positions.mean(axis=0)
    columns = [np.cross(axis, centred).ravel() for axis in axes]
    if translate:
        columns += [np.tile(e, len(positions)) for e in np.eye(3)]
    v = velocity.ravel()
    if columns:
        a = np.column_stack(columns)
        v = v - a @ np.linalg.lstsq(a, v, rcond=None)[0]
    return float(v @ v)


def estimate_time_offset(
    est: Trajectory,
    ref: Trajectory,
    mode: AlignMode = "4dof",
    search: float = 1.0,
    max_gap: float = 0.25,
    max_epochs: int = 4000,
) -> OffsetEstimate:
    """The offset that best matches the reference after the alignment of `mode`, with its 1-sigma.

    Cost: position RMSE after the alignment; a coarse grid over ±`search` (50 ms), a fine one
    around its best (5 ms), then a parabola; on at most `max_epochs` reference epochs. The
    1-sigma is the residual RMS (per axis) over the root of the information above.
    """
    if len(ref) > max_epochs:
        ref = ref.subset(np.linspace(0, len(ref) - 1, max_epochs).astype(int))
    est = Trajectory(est.stamps, est.positions, name=est.name)  # positions are all the cost needs
    solve, axes = _solver(mode)

    def residuals(offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Residuals after alignment, the estimate at the reference epochs, which epochs."""
        at_ref, valid = interpolate(est.shifted(offset), ref.stamps, max_gap)
        if valid.sum() < 10:
            return None
        target = ref.positions[valid]
        if solve is None:
            return at_ref.positions - target, at_ref.positions, valid
        r, t = solve(at_ref.positions, target)
        return r.apply(at_ref.positions) + t - target, at_ref.positions, valid

    def cost(offset: float) -> float:
        found = residuals(offset)
        return np.inf if found is None else float(np.sqrt(np.mean(np.sum(found[0] ** 2, axis=1))))

    best = 0.0
    for half, step in ((search, 0.05), (0.05, 0.005)):
        grid = best + np.arange(-half, half + step / 2, step)
        costs = np.array([cost(o) for o in grid])
        k = int(np.argmin(costs))
        best = float(grid[k])
    if not np.isfinite(costs[k]):
        raise ValueError("the estimate and the reference share too few epochs to find an offset")
    if 0 < k < len(grid) - 1 and np.all(np.isfinite(costs[k - 1 : k + 2])):
        c0, c1, c2 = costs[k - 1 : k + 2]
        denom = c0 - 2 * c1 + c2
        if denom > 0:
            best += 0.5 * step * (c0 - c2) / denom
    residual, positions, valid = residuals(best)  # type: ignore[misc]
    t = ref.stamps[valid] - best  # the estimate's own clock
    inner = (t >= est.stamps[0] + VELOCITY_SPAN) & (t <= est.stamps[-1] - VELOCITY_SPAN)
    info = _information(
        positions[inner], _velocity(est, t[inner]), axes, translate=solve is not None
    )
    sigma = max(float(np.sqrt(np.mean(residual**2))), MIN_RESIDUAL)
    std = float(sigma / np.sqrt(info)) if info > 0 else np.inf
    if std > MAX_STD:
        spread = f"{std:.2g} s" if std < 100 else "unbounded"
        return OffsetEstimate(
            0.0,
            std,
            f"the drive cannot tell it after `{mode}` alignment (1-sigma {spread}): a straight "
            "drive at constant speed only slides along itself; left unshifted",
        )
    if abs(best) >= search - step:
        return OffsetEstimate(
            0.0,
            std,
            f"the best offset is at the edge of the ±{search:g} s searched; left unshifted",
        )
    return OffsetEstimate(float(best), std)


def _velocity(est: Trajectory, t: np.ndarray) -> np.ndarray:
    """(N, 3) m/s: the estimate's velocity at its own times t, over ±`VELOCITY_SPAN` (t inside)."""
    columns = [
        np.interp(t + VELOCITY_SPAN, est.stamps, x) - np.interp(t - VELOCITY_SPAN, est.stamps, x)
        for x in est.positions.T
    ]
    return np.column_stack(columns) / (2 * VELOCITY_SPAN)
