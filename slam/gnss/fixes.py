"""GNSS fixes as graph measurements: gated (their quality, then `slam.gnss.gate`), placed in a
local ENU frame, weighted by their own covariance, and attached at their exact time between the
two scan nodes around them."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pymap3d

from slam.config.gnss import GnssAdvanced, GnssConfig
from slam.gnss.dropout import GnssDropout
from slam.gnss.gate import FixGate, gate_fixes
from slam.io.records import COVARIANCE_TYPE_UNKNOWN, GnssFix


@dataclass
class GnssMeasurement:
    """One accepted fix: antenna position in ENU (m), its 3x3 covariance (m^2), and where it
    falls between scan nodes: `index` and `index + 1`, a fraction `alpha` of the way."""

    stamp: float
    enu: np.ndarray
    covariance: np.ndarray
    index: int
    alpha: float


@dataclass
class GnssSelection:
    measurements: list[GnssMeasurement]
    origin: tuple[float, float, float] | None
    reasons: Counter = field(default_factory=Counter)  # every fix, used or not, by reason

    def summary(self) -> dict:
        return {
            "origin": None
            if self.origin is None
            else dict(zip(("latitude", "longitude", "altitude"), self.origin, strict=True)),
            "fixes": int(sum(self.reasons.values())),
            "used": len(self.measurements),
            "by_reason": dict(sorted(self.reasons.items())),
        }


def fix_covariance(fix: GnssFix, config: GnssConfig) -> np.ndarray:
    """The fix's ENU position covariance (variances, as NavSatFix reports them), with a floor;
    `default_std` where the receiver reports none, or NaN or negative variances (which measure
    nothing: floored, they would give the fix the highest weight there is)."""
    reported = np.asarray(fix.covariance, dtype=np.float64).reshape(3, 3)
    if (
        fix.covariance_type == COVARIANCE_TYPE_UNKNOWN
        or not np.all(np.isfinite(reported))
        or np.any(np.diag(reported) < 0)
    ):
        cov = np.eye(3) * config.advanced.default_std**2
    else:
        cov = 0.5 * (reported + reported.T)
    floor = config.advanced.min_std**2
    w, v = np.linalg.eigh(cov)
    return (v * np.maximum(w, floor)) @ v.T


def judge_fixes(
    fixes: Sequence[GnssFix],
    stamps: np.ndarray,
    lla: np.ndarray,
    chosen: np.ndarray,
    config: GnssConfig,
) -> FixGate:
    """`gate_fixes` on the fixes `chosen` (indices into `fixes`, `stamps`, `lla`), each given the
    3D std it is weighed with (the root of its covariance's trace) as the speed gate's slack:
    the mapper and the evaluation judge fixes alike."""
    std = np.array([np.sqrt(np.trace(fix_covariance(fixes[i], config))) for i in chosen])
    return gate_fixes(
        stamps[chosen], lla[chosen], std, config.max_speed, config.advanced.speed_sigmas
    )


def _gate(fix: GnssFix, config: GnssConfig) -> str | None:
    """Why a fix cannot be used, or None."""
    if not fix.has_position:
        return "no position"
    if fix.status < config.min_status:
        return f"status {fix.status} below {config.min_status}"
    std = fix.horizontal_std
    if not np.isfinite(std):  # no covariance reported: judged by the configured default
        return (
            f"no covariance, gnss.advanced.default_std above {config.max_std:g} m"
            if config.advanced.default_std > config.max_std
            else None
        )
    if std > config.max_std:
        return f"std above {config.max_std:g} m"
    return None


def select_fixes(
    fixes: Sequence[GnssFix],
    scan_stamps: np.ndarray,
    config: GnssConfig,
    dropout: GnssDropout | None = None,
) -> GnssSelection:
    """Gate every fix, convert the accepted ones to ENU and find their place between scan nodes.

    The origin is the first fix that passes the quality gates and agrees with the other fixes
    (see `slam.gnss.gate`), whatever the dropout, so that the variants of a study share one frame.
    """
    reasons: Counter = Counter()
    if not fixes or scan_stamps.size == 0:
        return GnssSelection([], config.origin, reasons)
    stamps = np.array([f.stamp for f in fixes])
    lla = np.array([[f.latitude, f.longitude, f.altitude] for f in fixes])
    gate = [_gate(f, config) for f in fixes]
    good = np.flatnonzero([g is None for g in gate])
    judged = judge_fixes(fixes, stamps, lla, good, config)
    for i, why in zip(good, judged.reasons, strict=True):
        gate[i] = why
    origin = config.origin
    if origin is None and judged.origin is not None:
        origin = tuple(float(v) for v in lla[good[judged.origin]])
    dropped = (
        dropout.reasons(stamps - scan_stamps[0], lla[:, 0], lla[:, 1])
        if dropout
        else [None] * len(fixes)
    )
    out: list[GnssMeasurement] = []
    for fix, why, drop in zip(fixes, gate, dropped, strict=True):
        if drop is not None:  # an outage hides every fix, good or bad
            why = f"dropout {drop}"
        if why is None:
            why, index, alpha = _place(fix.stamp, scan_stamps, config.advanced)
        if why is not None:
            reasons[why] += 1
            continue
        enu = np.array(pymap3d.geodetic2enu(fix.latitude, fix.longitude, fix.altitude, *origin))
        out.append(GnssMeasurement(fix.stamp, enu, fix_covariance(fix, config), index, alpha))
        reasons["used"] += 1
    _inflate_for_correlation(out, config.advanced.correlation_time)
    return GnssSelection(out, origin, reasons)


def _inflate_for_correlation(measurements: list[GnssMeasurement], correlation_time: float) -> None:
    """A receiver's errors drift slowly: ten fixes a second are not ten independent ones. Scale
    every variance by the number of fixes per correlation time (at the median fix interval)."""
    if len(measurements) < 2 or correlation_time <= 0:
        return
    interval = float(np.median(np.diff([m.stamp for m in measurements])))
    factor = max(1.0, correlation_time / max(interval, 1e-3))
    for m in measurements:
        m.covariance = m.covariance * factor


def _place(
    stamp: float, scan_stamps: np.ndarray, config: GnssAdvanced
) -> tuple[str | None, int, float]:
    """The scan interval holding `stamp`: (None, i, alpha) with stamp = t_i + alpha (t_i+1 - t_i);
    alpha is exactly 0 or 1 within `snap_time` of a node."""
    if stamp < scan_stamps[0] - config.snap_time or stamp > scan_stamps[-1] + config.snap_time:
        return "outside the scans' time", -1, 0.0
    i = int(np.clip(np.searchsorted(scan_stamps, stamp, side="right") - 1, 0, scan_stamps.size - 1))
    if i == scan_stamps.size - 1:
        return None, i, 0.0
    before, after = stamp - scan_stamps[i], scan_stamps[i + 1] - stamp
    if min(before, after) > config.max_gap:
        return f"more than {config.max_gap:g} s from a scan", -1, 0.0
    if before <= config.snap_time:
        return None, i, 0.0
    if after <= config.snap_time:
        return None, i, 1.0
    return None, i, float(before / (before + after))
