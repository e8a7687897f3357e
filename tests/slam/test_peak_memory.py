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
    """Its peak may start at its parent's (Linux keeps it across a fork): it is the larger of
    that and what the process holds now."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    before, now, during, after = json.loads(out.stdout)
    assert now > 1000  # the block is resident
    assert abs(during - max(before, now)) < 50  # MB, not KB or bytes; the peak, not a guess
    assert after >= during  # a peak, not the current size
