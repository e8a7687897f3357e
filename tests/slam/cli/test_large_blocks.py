"""The back end's large blocks go back to the OS when freed: without the fixed threshold, glibc
keeps 100 freed 2 MB arrays resident under one live block above them."""

from __future__ import annotations

import subprocess
import sys

import pytest

PROGRAM = """
import sys
import numpy as np
from slam.cli.large_blocks import release_large_blocks

def rss_mb():
    status = open("/proc/self/status").read().split("VmRSS:")[1]
    return int(status.split()[0]) / 1024

if sys.argv[1] == "fixed":
    assert release_large_blocks()
big = np.ones(2**21)
del big  # a freed 16 MB block raises glibc's threshold to 16 MB
base = rss_mb()
blocks = [np.ones(2**18) for _ in range(100)]  # 2 MB each
above = np.ones(2**18)
del blocks
print(rss_mb() - base)
"""


def resident_after_free(mode: str) -> float:
    done = subprocess.run(
        [sys.executable, "-c", PROGRAM, mode], capture_output=True, text=True, check=True
    )
    return float(done.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_freed_blocks_leave_the_process() -> None:
    assert resident_after_free("default") > 150.0  # what the loop search suffered
    assert resident_after_free("fixed") < 20.0
