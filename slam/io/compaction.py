"""One pass over a cloud's interleaved fields: keep the valid points, convert as they are copied.

Compiled with numba: numpy would need one pass over the whole message per field and per operation,
which costs more than reading the bag itself; this loop touches each point once.
"""

from __future__ import annotations

import numpy as np
from numba import njit

NO_FIELD_F32 = np.empty(0, np.float32)
NO_FIELD_U16 = np.empty(0, np.uint16)
NO_FIELD_F64 = np.empty(0, np.float64)


@njit(cache=True, nogil=True)
def _compact(
    x, y, z, intensity, ring, time, xyz, index, out_intensity, out_ring, out_time
):  # pragma: no cover - compiled
    has_intensity = intensity.shape[0] > 0
    has_ring = ring.shape[0] > 0
    has_time = time.shape[0] > 0
    m = 0
    for i in range(x.shape[0]):
        a = np.float64(x[i])
        b = np.float64(y[i])
        c = np.float64(z[i])
        r2 = a * a + b * b + c * c  # non-finite if any coordinate is; zero for a no-return
        if np.isfinite(r2) and r2 > 0.0:
            xyz[m, 0] = a
            xyz[m, 1] = b
            xyz[m, 2] = c
            index[m] = i
            if has_intensity:
                out_intensity[m] = intensity[i]
            if has_ring:
                out_ring[m] = ring[i]
            if has_time:
                out_time[m] = np.float64(time[i])
            m += 1
    return m


def compact_valid(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    intensity: np.ndarray | None,
    ring: np.ndarray | None,
    time: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(xyz float64, index, intensity float32, ring uint16, time float64, as recorded) of the
    points with finite, non-zero coordinates; optional fields are None where not given."""
    n = x.shape[0]
    xyz = np.empty((n, 3), np.float64)
    index = np.empty(n, np.int64)
    out_i = np.empty(n if intensity is not None else 0, np.float32)
    out_r = np.empty(n if ring is not None else 0, np.uint16)
    out_t = np.empty(n if time is not None else 0, np.float64)
    m = _compact(
        x, y, z,
        NO_FIELD_F32 if intensity is None else intensity,
        NO_FIELD_U16 if ring is None else ring,
        NO_FIELD_F64 if time is None else time,
        xyz, index, out_i, out_r, out_t,
    )  # fmt: skip
    return (
        xyz[:m],
        index[:m],
        None if intensity is None else out_i[:m],
        None if ring is None else out_r[:m],
        None if time is None else out_t[:m],
    )
