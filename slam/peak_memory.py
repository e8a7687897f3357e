"""The process's peak resident memory so far, recorded at the end of each stage of a run so that
run.json says which stage set the peak (a drive of an hour should not hold its scans)."""

from __future__ import annotations

import resource
import sys
from pathlib import Path

STATUS = Path("/proc/self/status")


def peak_rss_mb() -> float:
    """Largest resident set of this process since it started, in MB (its threads included).

    On Linux this is the kernel's high-water mark of the process's own memory (VmHWM):
    getrusage's peak starts at that of the process that started this one, so a run started by a
    script that had just held 800 MB would report 800 MB for its first stage."""
    if STATUS.exists():
        for line in STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 2**10  # kB
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes there, KB here
