"""Errors split by GNSS availability: in outages or not, by fix quality, by time since the last
good fix (how fast drift grows in a dropout)."""

from __future__ import annotations

import numpy as np

from evaluation.metrics import statistics
from slam.geometry.trajectory import QUALITIES

SINCE_LOSS_BINS = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0, np.inf)


def time_since_good(stamps: np.ndarray, good: np.ndarray) -> np.ndarray:
    """Seconds since the latest good-fix stamp at or before each stamp (inf before the first)."""
    good = np.sort(good)
    i = np.searchsorted(good, stamps, side="right") - 1
    since = np.full(stamps.shape, np.inf)
    ok = i >= 0
    since[ok] = stamps[ok] - good[i[ok]]
    return since


def outage_windows(
    since: np.ndarray, stamps: np.ndarray, threshold: float
) -> list[tuple[float, float]]:
    """(start, end) of the runs of epochs more than `threshold` seconds after a good fix."""
    inside = since > threshold
    edges = np.flatnonzero(np.diff(np.r_[0, inside.astype(int), 0]))
    return [
        (float(stamps[a]), float(stamps[b - 1]))
        for a, b in zip(edges[::2], edges[1::2], strict=True)
    ]


def split_errors(
    stamps: np.ndarray,
    error: np.ndarray,
    good_fix_stamps: np.ndarray,
    quality: np.ndarray | None,
    threshold: float = 1.0,
) -> dict:
    """Statistics of `error` (per epoch) during outages and not, by quality, by time since loss."""
    since = time_since_good(stamps, good_fix_stamps)
    outage = since > threshold
    bins = np.digitize(np.where(np.isfinite(since), since, 1e12), SINCE_LOSS_BINS[1:-1])
    windows = outage_windows(since, stamps, threshold)
    result = {
        "outage_threshold_s": threshold,
        "outage": statistics(error[outage]),
        "covered": statistics(error[~outage]),
        "outages": len(windows),
        "longest_outage_s": max((b - a for a, b in windows), default=0.0),
        "since_loss": {
            "bins_s": [
                f"{SINCE_LOSS_BINS[i]:g}-{SINCE_LOSS_BINS[i + 1]:g}"
                for i in range(len(SINCE_LOSS_BINS) - 1)
            ],
            "mean": [
                float(error[bins == i].mean()) if np.any(bins == i) else None
                for i in range(len(SINCE_LOSS_BINS) - 1)
            ],
            "count": [int(np.sum(bins == i)) for i in range(len(SINCE_LOSS_BINS) - 1)],
        },
    }
    if quality is not None:
        result["by_quality"] = {
            QUALITIES[q]: statistics(error[quality == q]) for q in np.unique(quality)
        }
    return result


def nearest_quality(
    stamps: np.ndarray, gnss_stamps: np.ndarray, gnss_quality: np.ndarray
) -> np.ndarray:
    """The quality of the GNSS epoch nearest in time to each stamp."""
    i = np.clip(np.searchsorted(gnss_stamps, stamps), 1, len(gnss_stamps) - 1)
    left = np.abs(stamps - gnss_stamps[i - 1]) <= np.abs(gnss_stamps[i] - stamps)
    return gnss_quality[np.where(left, i - 1, i)]
