"""The process's peak resident memory so far, recorded at the end of each stage of a run so that
run.json says which stage set the peak (a drive of an hour should not hold its scans)."""

from __future__ import annotations

import resource
import sys


def peak_rss_mb() -> float:
    """Largest resident set of this process since it started, in MB (its threads included)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes there, KB here
