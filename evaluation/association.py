"""Associate an estimate with a reference in time: interpolation at reference stamps, offsets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Slerp

from slam.geometry.trajectory import Trajectory


@dataclass
class Matched:
    """Estimate interpolated at the reference epochs it covers (both in the same order)."""

    ref: Trajectory
    est: Trajectory
    ref_index: np.ndarray  # indices into the original reference


def interpolate(traj: Trajectory, t: np.ndarray, max_gap: float) -> tuple[Trajectory, np.ndarray]:
    """`traj` at times t (linear in position, slerp in orientation); valid only where the two
    neighbouring samples are at most `max_gap` apart (or t hits a sample exactly)."""
    s = traj.stamps
    i = np.searchsorted(s, t, side="right") - 1
    inside = (i >= 0) & (t <= s[-1])
    i = np.clip(i, 0, len(s) - 2) if len(s) > 1 else np.zeros_like(i)
    nxt = np.minimum(i + 1, len(s) - 1)
    exact = inside & ((np.abs(t - s[i]) < 1e-9) | (np.abs(t - s[nxt]) < 1e-9))
    gap = s[nxt] - s[i]
    valid = inside & ((gap <= max_gap) | exact)
    tv = t[valid]
    if len(s) == 1:
        positions = np.repeat(traj.positions, tv.size, axis=0)
    else:
        w = np.clip((tv - s[i[valid]]) / np.maximum(gap[valid], 1e-12), 0, 1)[:, None]
        positions = (1 - w) * traj.positions[i[valid]] + w * traj.positions[i[valid] + 1]
    orientations = None
    if traj.orientations is not None and len(s) > 1:
        orientations = Slerp(s, traj.orientations)(np.clip(tv, s[0], s[-1]))
    return Trajectory(tv, positions, orientations, None, traj.name), valid


def associate(
    est: Trajectory, ref: Trajectory, max_gap: float = 0.25, offset: float = 0.0
) -> Matched:
    """The estimate (its stamps shifted by `offset`) at every reference epoch it covers."""
    shifted = est.shifted(offset) if offset else est
    at_ref, valid = interpolate(shifted, ref.stamps, max_gap)
    idx = np.flatnonzero(valid)
    if idx.size < 2:
        raise ValueError(
            f"{est.name or 'estimate'} and {ref.name or 'reference'} share fewer than 2 epochs "
            f"(estimate {est.stamps[0]:.3f}-{est.stamps[-1]:.3f} s, reference {ref.stamps[0]:.3f}-{ref.stamps[-1]:.3f} s)"
        )
    return Matched(ref.subset(idx), at_ref, idx)
