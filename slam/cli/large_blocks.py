"""Large blocks from the OS and back to it, for a long run.

glibc's malloc raises its mmap threshold each time a large block is freed, up to 32 MB. After
that, arrays of a few MB made and dropped again and again (the registration's Gaussian map,
rebuilt every 50 scans; the loop search's targets, on two threads) come from the heap arenas,
and a freed block below a live one stays resident. Fixing the threshold at 1 MiB sends them to
mmap, which returns them on free, while a scan's smaller arrays stay on the faster heap: on a
40-minute drive the loop search then peaks 130 MB lower, in the same time. Elsewhere (macOS,
musl) nothing changes."""

from __future__ import annotations

import ctypes
import sys

M_MMAP_THRESHOLD = -3  # mallopt's parameter number in glibc's malloc.h
THRESHOLD = 1 << 20  # bytes


def release_large_blocks() -> bool:
    """Fix glibc's mmap threshold; whether it took effect (False off glibc)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, THRESHOLD))
