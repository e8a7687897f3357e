"""Gaps in the scan stream much longer than a sweep: a paused recording, or a header stamp that
is wrong (a first scan stamped 0, in 1970, stretches a drive to 1.7e9 s and must not pass
without a word)."""

from __future__ import annotations

import numpy as np

GAP_SWEEPS = 10.0  # a gap longer than this many sweep periods is reported


def scan_gaps(stamps: np.ndarray, sweep_period: float) -> dict[str, float | int]:
    """run.json counts: how many gaps between consecutive scans exceed GAP_SWEEPS sweep periods,
    the longest gap (s) and the scan it ends at."""
    gaps = np.diff(np.asarray(stamps, dtype=np.float64))
    if gaps.size == 0:
        return {"scan_gaps": 0, "longest_scan_gap_s": 0.0, "longest_scan_gap_at": 0}
    k = int(np.argmax(gaps))
    return {
        "scan_gaps": int(np.count_nonzero(gaps > GAP_SWEEPS * sweep_period)),
        "longest_scan_gap_s": float(gaps[k]),
        "longest_scan_gap_at": k + 1,
    }
