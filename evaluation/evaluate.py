"""One estimate against one reference: association, alignment, every metric, as one result.

APE and RPE are evo's own, through its API. evo is an optional extra (GPL-3.0), imported only
here and only when installed; without it `ape` and `rpe` are None and a note says why.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.association import Matched, associate
from evaluation.metrics import GlobalError, PerSecond, global_error, per_second, statistics
from evaluation.reference import GnssEpochs
from evaluation.run_folder import RunGnss
from evaluation.segments import nearest_quality, split_errors, time_since_good
from evaluation.time_offset import OffsetEstimate, estimate_time_offset
from slam.geometry.alignment import AlignMode, alignment, collinear
from slam.geometry.trajectory import QUALITIES, Trajectory


@dataclass
class EvaluationOptions:
    align: AlignMode = "start"
    align_first: float | None = None  # seconds of the start to align on (se3, 4dof); None: all
    delta: float = 1.0  # s, per-second window
    max_gap: float = 0.25  # s, largest gap interpolated over
    time_offset: float | None = 0.0  # s added to the estimate's stamps; None: estimate it
    lever_arm: tuple[float, float, float] = (
        0.0,
        0.0,
        0.0,
    )  # GNSS antenna in the estimate's body frame
    outage_after: float = 1.0  # s without a good fix that count as an outage
    dropouts: list[tuple[float, float]] = field(default_factory=list)  # absolute times without GNSS
    rpe_delta: float = 1.0
    rpe_unit: str = "frames"


@dataclass
class Evaluation:
    name: str
    matched: Matched  # reference epochs and the aligned estimate at them
    time_offset: float
    global_error: GlobalError
    per_second: PerSecond
    ape: dict[str, float] | None  # None without evo
    rpe: dict[str, float] | None  # None without evo or without orientations
    segments: dict[str, Any]
    since_good_fix: np.ndarray  # s since the last good GNSS fix, per reference epoch
    options: EvaluationOptions
    excluded: dict[str, int]  # reference epochs left out, by reason
    estimate_excluded: dict[str, int]  # estimate rows left out (a file's NaN rows), by reason
    to_reference: tuple[Rotation, np.ndarray]  # the alignment: estimate frame to reference frame
    offset_estimate: OffsetEstimate | None = None  # when the offset was estimated
    notes: list[str] = field(default_factory=list)  # one line each: what a reader must know

    def summary(self) -> dict[str, Any]:
        """What metrics.json holds (metres and seconds)."""
        horizontal = statistics(self.global_error.horizontal)
        return {
            "name": self.name,
            "global_error": {k: horizontal[k] for k in ("mean", "median", "rmse", "max", "final")}
            | {"horizontal": horizontal, "3d": statistics(self.global_error.full)},
            "per_second": self.per_second.summary(),
            "ape": self.ape,
            "rpe": self.rpe,
            "time_offset": self.time_offset,
            "time_offset_estimate": self.offset_estimate and self.offset_estimate.summary(),
            "segments": self.segments,
            "alignment": self.options.align,
            "epochs": len(self.matched.ref),
            "duration_s": self.matched.ref.duration,
            "reference_excluded": self.excluded,
            "estimate_excluded": self.estimate_excluded,
            "notes": self.notes,
        }


def antenna_track(est: Trajectory, lever_arm: tuple[float, float, float]) -> Trajectory:
    """Where the GNSS antenna was, given the estimate's body poses."""
    lever = np.asarray(lever_arm, dtype=np.float64)
    if not lever.any():
        return est
    if est.orientations is None:
        raise ValueError(f"{est.name}: a lever arm needs the estimate's orientations")
    out = est.subset(np.arange(len(est)))
    out.positions = est.positions + est.orientations.apply(lever)
    return out


def evaluate(
    est: Trajectory,
    ref: Trajectory,
    options: EvaluationOptions,
    gnss: GnssEpochs | None = None,
    run_gnss: RunGnss | None = None,
) -> Evaluation:
    """Every metric of `est` against `ref`; outages are those of `run_gnss` when the estimate is a
    run's, else those of the reference's GNSS."""
    est = antenna_track(est, options.lever_arm)
    notes: list[str] = []
    offset, found = options.time_offset, None
    if offset is None:
        found = estimate_time_offset(est, ref, options.align, max_gap=options.max_gap)
        offset = found.offset
        if found.refused:
            notes.append(f"time offset not estimated: {found.refused}")
    matched = associate(est, ref, options.max_gap, offset)
    r, t = alignment(matched.est, matched.ref, options.align, options.align_first)
    aligned = matched.est.transformed(r, t)
    line = options.align == "se3" and collinear(matched.est.positions, matched.ref.positions)
    if line:
        notes.append(
            "se3 alignment of a straight drive: the rotation about its line is free, left at zero"
        )
    evo_ape, evo_rpe = _evo_errors(matched, aligned, options, line, notes)
    result = Matched(matched.ref, aligned, matched.ref_index)
    err = global_error(aligned, matched.ref)
    ps = per_second(aligned, matched.ref, options.delta, options.max_gap)
    good, quality, source = _good_fixes(err, matched.ref, gnss, run_gnss, options)
    segments = split_errors(err.stamps, err.horizontal, good, quality, options.outage_after)
    segments["good_fixes"] = source
    return Evaluation(
        name=est.name,
        matched=result,
        time_offset=float(offset),
        global_error=err,
        per_second=ps,
        ape=evo_ape,
        rpe=evo_rpe,
        segments=segments,
        since_good_fix=time_since_good(err.stamps, good),
        options=options,
        excluded=dict(ref.excluded),
        estimate_excluded=dict(est.excluded),
        to_reference=(r, t),
        offset_estimate=found,
        notes=notes,
    )


EVO_MISSING = "APE and RPE not computed: evo is not installed (pip install 'solarslam[evo]')"


def evo_metrics() -> ModuleType | None:
    """`evaluation.evo_metrics`, or None when evo is not installed."""
    try:
        return importlib.import_module("evaluation.evo_metrics")
    except ModuleNotFoundError as exc:
        if exc.name != "evo" and not str(exc.name).startswith("evo."):
            raise
        return None


def _evo_errors(
    matched: Matched, aligned: Trajectory, options: EvaluationOptions, line: bool, notes: list[str]
) -> tuple[dict[str, float] | None, dict[str, float] | None]:
    """evo's APE and RPE of the aligned estimate; (None, None) and a note without evo. On all
    epochs of a drive that is not a line, se3 is evo's own alignment (exactly `evo_ape -a`)."""
    evo = evo_metrics()
    if evo is None:
        notes.append(EVO_MISSING)
        return None, None
    if options.align == "se3" and options.align_first is None and not line:
        ape = evo.ape(matched.est, matched.ref, align_se3=True)
    else:
        ape = evo.ape(aligned, matched.ref)
    return ape, evo.rpe(aligned, matched.ref, options.rpe_delta, options.rpe_unit)


def _good_fixes(
    err: GlobalError,
    ref: Trajectory,
    gnss: GnssEpochs | None,
    run_gnss: RunGnss | None,
    options: EvaluationOptions,
) -> tuple[np.ndarray, np.ndarray | None, str]:
    """Stamps of the good fixes outside the dropouts, each epoch's fix quality, and what the good
    fixes are: those the run used, else the reference's RTK-fixed ones. The run's fixes keep their
    stamps: they are GNSS stamps, on the reference's clock already (the bag's GNSS, or the
    simulator's truth beside it); the time offset is the estimate's (its LiDAR clock), not theirs.
    Without any GNSS information, every reference epoch counts as covered but for the dropouts."""
    fixed = QUALITIES.index("rtk_fixed")
    quality = None
    if gnss is not None:
        good, source = gnss.stamps[gnss.quality == fixed], "the reference's rtk_fixed fixes"
        quality = nearest_quality(err.stamps, gnss.stamps, gnss.quality)
    elif ref.quality is not None and np.any(ref.quality != QUALITIES.index("truth")):
        good, quality = ref.stamps[ref.quality == fixed], ref.quality
        source = "the reference's rtk_fixed epochs"
    else:  # a truth reference: GNSS lost only in the dropouts
        good, source = err.stamps, "every reference epoch (a truth reference)"
    if run_gnss is not None:
        good, source = run_gnss.stamps, run_gnss.describe()
    for a, b in options.dropouts:
        good = good[(good < a) | (good > b)]
    return good, quality, source
