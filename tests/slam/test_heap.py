"""The back end's memory goes back to the OS when freed: without the fixed threshold, glibc
keeps 100 freed 2 MB arrays resident under one live block above them; small blocks freed under
a live one stay until the heap is handed back."""

from __future__ import annotations

import subprocess
import sys

import pytest

PROGRAM = """
import sys
import numpy as np
from slam.heap import release_large_blocks, return_freed_heap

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

SMALL_BLOCKS = """
import sys
from slam.heap import return_freed_heap

def rss_mb():
    status = open("/proc/self/status").read().split("VmRSS:")[1]
    return int(status.split()[0]) / 1024

base = rss_mb()
blocks = [bytearray(4000) for _ in range(50_000)]  # 200 MB in small blocks
above = bytearray(4000)
del blocks
if sys.argv[1] == "returned":
    assert return_freed_heap()
print(rss_mb() - base)
"""


def resident_after_free(mode: str, program: str = PROGRAM) -> float:
    done = subprocess.run(
        [sys.executable, "-c", program, mode], capture_output=True, text=True, check=True
    )
    return float(done.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_freed_blocks_leave_the_process() -> None:
    assert resident_after_free("default") > 150.0  # what the loop search suffered
    assert resident_after_free("fixed") < 20.0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_freed_small_blocks_leave_when_the_heap_is_handed_back() -> None:
    assert resident_after_free("kept", SMALL_BLOCKS) > 150.0
    assert resident_after_free("returned", SMALL_BLOCKS) < 20.0
