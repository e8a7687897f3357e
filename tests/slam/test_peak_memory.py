"""The peak resident memory a run reports per stage."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

PROBE = """
import json, os, numpy as np
from slam.peak_memory import peak_rss_mb
def resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
before = peak_rss_mb()
block = np.ones(2**30 // 8)  # 1 GB, every page written
now = resident_mb()
during = peak_rss_mb()
del block
print(json.dumps([before, now, during, peak_rss_mb()]))
"""


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs Linux's /proc")
def test_the_peak_is_the_largest_resident_size_in_mb_and_stays_after_a_free() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    before, now, during, after = json.loads(out.stdout)
    assert now > 1000  # the block is resident
    assert before < 500  # a fresh interpreter's own
    assert abs(during - now) < 50  # MB, not KB or bytes; the peak, not a guess
    assert after > during - 1  # a peak, not the current size (the kernel counts in batches)


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs Linux's /proc")
def test_a_process_started_by_a_large_one_reports_its_own_peak() -> None:
    """getrusage would hand the child its parent's 1 GB peak."""
    parent = (
        "import subprocess, sys, numpy as np\n"
        "block = np.ones(2**30 // 8)\n"
        "child = 'from slam.peak_memory import peak_rss_mb; print(peak_rss_mb())'\n"
        "print(subprocess.run([sys.executable, '-c', child], capture_output=True, text=True).stdout)"
    )
    out = subprocess.run([sys.executable, "-c", parent], capture_output=True, text=True, check=True)
    assert 0 < float(out.stdout) < 500
