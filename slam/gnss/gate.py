"""Which GNSS fixes can be true at all: the gate the mapper and the evaluation share.

A receiver's garbage comes in two kinds. Impossible coordinates (latitude 91, NaN, a position at
"null island" 0, 0, the default of many receivers before their first fix, an altitude no vehicle
drives at) are named one by one. Fixes the vehicle cannot have reached (a jump of hundreds of
kilometres, a cluster of multipath fixes tens of metres off) are found against the other fixes:
two fixes agree when the distance between them could be driven at `max_speed` in the time between
them, with `sigmas` times their combined std as slack. The fixes kept are the largest set of fixes
that agree one after the other in time order, so neither a bad first fix nor a short run of bad
fixes that agree among themselves can pull the others out: a fix is judged by the majority, not by
the fix before it.

The gate is against the fixes, not against the odometry: the odometry is what GNSS is there to
correct (it drifts, and KISS-ICP slips now and then), so a fix that disagrees with it is not
necessarily the wrong one. Metre-scale errors that pass the gate are left to the robust kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d

IMPOSSIBLE = "impossible coordinates"
UNREACHABLE = "unreachable (speed)"
MAX_SPEED = 40.0  # m/s: no ground vehicle that maps a park or a street is faster
SPEED_SIGMAS = 3.0
ALTITUDES = (-1000.0, 10000.0)  # m above the ellipsoid: below the Dead Sea, above any road


@dataclass
class FixGate:
    """The verdict on each fix (None: kept) and the fix the ENU origin is best taken from."""

    reasons: list[str | None]
    origin: int | None


def impossible(lla: np.ndarray) -> np.ndarray:
    """(N,) True where lat, lon, alt (N, 3) cannot be a position on Earth's surface."""
    lat, lon, alt = lla.T
    with np.errstate(invalid="ignore"):
        return (
            ~np.isfinite(lla).all(axis=1)
            | (np.abs(lat) > 90.0)
            | (np.abs(lon) > 180.0)
            | ((lat == 0.0) & (lon == 0.0))
            | (alt < ALTITUDES[0])
            | (alt > ALTITUDES[1])
        )


def gate_fixes(
    stamps: np.ndarray,
    lla: np.ndarray,
    std: np.ndarray,
    max_speed: float = MAX_SPEED,
    sigmas: float = SPEED_SIGMAS,
) -> FixGate:
    """Judge fixes (stamps (N,) s, lla (N, 3) degrees and metres, std (N,) m, the 3D position
    std). The origin is the earliest kept fix: it agrees with the next kept one and, through them,
    with the majority. Where no fix agrees with another (scattered garbage), none is kept; a lone
    fix has none to disagree with, and is."""
    reasons: list[str | None] = [None] * len(stamps)
    bad = impossible(lla)
    for i in np.flatnonzero(bad):
        reasons[i] = IMPOSSIBLE
    candidates = np.flatnonzero(~bad)
    if candidates.size == 0:
        return FixGate(reasons, None)
    candidates = candidates[np.argsort(stamps[candidates], kind="stable")]
    kept = _majority(
        stamps[candidates], _positions(lla[candidates]), std[candidates], max_speed, sigmas
    )
    if kept.sum() == 1 and candidates.size > 1:  # no fix agrees with any other: none is true
        kept[:] = False
    for i in candidates[~kept]:
        reasons[i] = UNREACHABLE
    if not kept.any():
        return FixGate(reasons, None)
    return FixGate(reasons, int(candidates[np.flatnonzero(kept)[0]]))


def _positions(lla: np.ndarray) -> np.ndarray:
    """(N, 3) m in a tangent frame at the median fix: near the majority whatever the outliers."""
    centre = np.median(lla, axis=0)
    return np.column_stack(pymap3d.geodetic2enu(lla[:, 0], lla[:, 1], lla[:, 2], *centre))


def _majority(
    stamps: np.ndarray, pos: np.ndarray, std: np.ndarray, max_speed: float, sigmas: float
) -> np.ndarray:
    """(N,) True for the largest chain of time-ordered fixes in which each is reachable from the
    one before. Runs of consecutive agreeing fixes are taken whole, so the chain is a longest path
    over the runs (one or two per outlier, but nearly one per fix where the fixes jitter by more
    than their std claims), joined where a run's last fix reaches a later run's first. A run is also cut where the fixes stop for a while (more than three times their
    usual interval): across an outage a bad run reaches the good fixes on either side, and taken
    whole with them it would push out the good fixes on its other side."""

    starts, ends = runs(stamps, pos, std, max_speed, sigmas)
    best = ends - starts + 1  # fixes in the best chain that ends with each run
    before = np.full(len(starts), -1)
    # A run that ended `horizon` or more before another starts reaches it whatever the positions:
    # no two fixes are farther apart than the diagonal of their bounding box (the slack only
    # adds). Those old runs are summed up in a running best (the earliest of its maximum, like
    # np.argmax), so only the recent ones are tested: linear in the runs, not quadratic.
    diagonal = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0)))
    # a margin for rounding: relative on the distances, a millisecond on epoch-sized stamps
    horizon = diagonal * (1.0 + 1e-6) / max_speed + 1e-3 if max_speed > 0 else np.inf
    end_stamps, end_pos, end_std = stamps[ends], pos[ends], std[ends]  # in time order
    old = 0  # runs [0, old) ended `horizon` or more before run s starts
    old_best, old_run = 0, -1
    for s in range(1, len(starts)):
        j = starts[s]
        while old < s and end_stamps[old] <= stamps[j] - horizon:
            if best[old] > old_best:
                old_best, old_run = int(best[old]), old
            old += 1
        r = old_run
        if old < s:  # reachable() on the recent runs, on slices
            distance = np.linalg.norm(pos[j] - end_pos[old:s], axis=1)
            slack = sigmas * np.hypot(end_std[old:s], std[j])
            joins = distance <= max_speed * (stamps[j] - end_stamps[old:s]) + slack
            chains = np.where(joins, best[old:s], 0)
            nearer = int(np.argmax(chains))  # the earliest of the longest
            if chains[nearer] > old_best:  # ties go to the old run: the earlier index
                r = old + nearer
        if r >= 0:
            before[s], best[s] = r, best[s] + best[r]
    return chain_fixes(len(stamps), starts, ends, best, before)


def reachable(
    stamps: np.ndarray,
    pos: np.ndarray,
    std: np.ndarray,
    max_speed: float,
    sigmas: float,
    i: np.ndarray,
    j: np.ndarray,
) -> np.ndarray:
    """Whether fix j could be driven to from fix i (element-wise), with the fixes' std as slack."""
    distance = np.linalg.norm(pos[j] - pos[i], axis=1)
    slack = sigmas * np.hypot(std[i], std[j])
    return distance <= max_speed * (stamps[j] - stamps[i]) + slack


def runs(
    stamps: np.ndarray, pos: np.ndarray, std: np.ndarray, max_speed: float, sigmas: float
) -> tuple[np.ndarray, np.ndarray]:
    """First and last fix of each run of consecutive fixes that agree, cut at outages too."""
    n = len(stamps)
    step = np.diff(stamps)
    moving = step[step > 0]  # repeated stamps do not make the usual interval zero
    outage = step > 3.0 * np.median(moving) if moving.size else np.zeros(n - 1, dtype=bool)
    agree = reachable(stamps, pos, std, max_speed, sigmas, np.arange(n - 1), np.arange(1, n))
    starts = np.r_[0, np.flatnonzero(~agree | outage) + 1]
    return starts, np.r_[starts[1:] - 1, n - 1]


def chain_fixes(
    n: int, starts: np.ndarray, ends: np.ndarray, best: np.ndarray, before: np.ndarray
) -> np.ndarray:
    """(n,) True for the fixes of the longest chain, followed back from its last run."""
    kept = np.zeros(n, dtype=bool)
    s = int(np.argmax(best))
    while s >= 0:
        kept[starts[s] : ends[s] + 1] = True
        s = int(before[s])
    return kept
