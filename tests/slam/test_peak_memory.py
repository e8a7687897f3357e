"""The peak resident memory a run reports per stage."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, numpy as np
from slam.peak_memory import peak_rss_mb
before = peak_rss_mb()
block = np.ones(2**30 // 8)  # 1 GB, every page written: past any start-up peak
during = peak_rss_mb()
del block
print(json.dumps([before, during, peak_rss_mb()]))
"""


def test_peak_grows_by_what_is_touched_and_stays_after_it_is_freed() -> None:
    """In a fresh interpreter, whose peak so far is its start-up."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    before, during, after = json.loads(out.stdout)
    assert 600 < during - before < 1100  # reported in MB, not KB or bytes
    assert after >= during  # a peak, not the current size
