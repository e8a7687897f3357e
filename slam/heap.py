"""The heap and the OS, for the back end and the outputs of a long run.

glibc's malloc raises its mmap threshold each time a large block is freed, up to 32 MB. After
that, the loop search's arrays (a few MB each, made and dropped for every target on two threads)
come from the heap arenas, and a freed block below a live one stays resident. Fixing the
threshold at 1 MiB sends them to mmap, which returns them on free: on a 40-minute drive the loop
search then peaks 130 MB lower, in the same time. The pass is left as it is: with the threshold
fixed from its start, its CPU time per scan grew from 0.030 s to 0.036 s over 40 minutes (the
growing submaps' arrays, copied at every scan, then come from mmap each time). Elsewhere
(macOS, musl) nothing changes.

Blocks below the threshold stay in the heap when freed, for the next small ones. After the back
end, the graph's and the loop search's leave about 120 MB there on a 40-minute drive, which the
outputs' arrays (mmapped, being large) cannot use: they are handed back before the outputs,
and again after the map."""

from __future__ import annotations

import ctypes
import sys

M_MMAP_THRESHOLD = -3  # mallopt's parameter number in glibc's malloc.h
THRESHOLD = 1 << 20  # bytes


def _glibc(name: str):
    """glibc's function `name`, or None off Linux or where the C library lacks it."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return getattr(ctypes.CDLL("libc.so.6"), name)
    except (OSError, AttributeError):
        return None


def release_large_blocks() -> bool:
    """Fix glibc's mmap threshold; whether it took effect (False off glibc)."""
    mallopt = _glibc("mallopt")
    return mallopt is not None and bool(mallopt(M_MMAP_THRESHOLD, THRESHOLD))


def return_freed_heap() -> bool:
    """Give the heap's free pages back to the OS (malloc_trim); whether glibc did any."""
    trim = _glibc("malloc_trim")
    return trim is not None and bool(trim(0))
