"""Moving things out of the submaps: a voxel that other scans see through is not there for good.

Each scan becomes a spherical range image: the nearest return per azimuth x elevation bin, and
the nearest over each bin's window (3 bins across, up and down to the next beams), so that an edge,
a gap between beams or a porous leaf is never taken for free space. A submap voxel projected into
it is *free* where the window's nearest return lies clearly beyond it (or, above the horizon, where
there is no return at all: the sky), and *hit* where that return lies at its range. A person or a
second mower occupies its voxels for a few scans and is seen through in many more; a wall, a pole
or a panel is hit whenever it is in view; porous vegetation is seen through now and then but hit
as often.
"""

from __future__ import annotations

import numpy as np
from numba import njit

AZIMUTH_BINS = 1024  # 0.35 deg: finer than a 512-column sensor, the window bridges its gaps
ELEVATION_STEP = np.deg2rad(0.5)  # rad: half a 64-beam spacing over 33 deg, as finely as above
ELEVATION_LIMIT = np.deg2rad(45.0)  # rad: the image spans +-45 deg (an OS0's field of view)
NEAR = 1.5  # m: closer voxels are not tested (the vehicle's own returns are cropped there)
FAR = 40.0  # m: farther voxels are not tested (sparse returns, no reliable "no return")
MARGIN = 0.3  # m: a return must lie this much beyond a voxel to see through it ...
MARGIN_PER_METRE = 0.02  # ... plus this much per metre of range (pose and beam-width errors)
FREE_RATIO = 3.0  # a voxel is dropped when it is free in this many times the scans it is hit in
MIN_FREE = 8  # and free in at least this many scans
TEST_EVERY = 3  # scans: one in three tests the voxels (neighbours see nearly the same)
EARLIER = 20  # tests: a new voxel is also tested by the last 20 testing scans (6 s at 10 Hz)

_ELEVATION_BINS = int(np.ceil(2 * ELEVATION_LIMIT / ELEVATION_STEP))


@njit(cache=True, nogil=True)
def _window(image, reach):  # pragma: no cover - compiled
    """The nearest value over each bin's window (one bin either side across, `reach` rows up
    and down), one axis at a time."""
    el_bins, az_bins = image.shape
    across = np.empty_like(image)
    for e in range(el_bins):
        for a in range(az_bins):
            left, mid, right = image[e, a - 1], image[e, a], image[e, (a + 1) % az_bins]
            across[e, a] = min(left, mid, right)
    out = across.copy()
    for e in range(el_bins):
        for other in range(e - reach, e + reach + 1):
            if other != e and 0 <= other < el_bins:
                out[e] = np.minimum(out[e], across[other])
    return out


@njit(cache=True, nogil=True)
def _images(points, az_bins, el_step, el_limit, el_bins):  # pragma: no cover - compiled
    """The nearest return per bin, then the nearest over each bin's window (inf where none); and
    the lowest and highest rows with a return (the field of view, as far as it is known)."""
    image = np.full((el_bins, az_bins), np.inf, np.float32)
    low, high = el_bins, -1
    az_scale = az_bins / (2.0 * np.pi)
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        r = np.sqrt(x * x + y * y + z * z)
        if r <= 0.0:
            continue
        e = int((np.arcsin(z / r) + el_limit) / el_step)
        if e < 0 or e >= el_bins:
            continue
        a = int((np.arctan2(y, x) + np.pi) * az_scale) % az_bins
        if r < image[e, a]:
            image[e, a] = r
        low, high = min(low, e), max(high, e)
    rows = 0  # rows with a return: fewer than the span where the beams lie farther apart
    for e in range(low, high + 1):
        rows += np.any(image[e] < np.inf)
    reach = max(1, int(round((high - low + 1) / max(rows, 1))))  # a beam on either side
    return _window(image, reach), low, high


@njit(cache=True, nogil=True, fastmath={"nsz", "arcp", "contract", "afn"})
def _count(
    near,
    low,
    high,
    points,
    rotation,
    translation,
    el_step,
    el_limit,
    hits,
    free,
    near_r,
    far_r,
    m0,
    m1,
):  # pragma: no cover - compiled
    """Project `points` (moved into the scan's frame by rotation, translation) into the image
    and add to their hit and free counts; rows outside low..high are outside the field of view."""
    el_bins, az_bins = near.shape
    az_scale = az_bins / (2.0 * np.pi)
    for p in range(points.shape[0]):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        x = rotation[0, 0] * px + rotation[0, 1] * py + rotation[0, 2] * pz + translation[0]
        y = rotation[1, 0] * px + rotation[1, 1] * py + rotation[1, 2] * pz + translation[1]
        z = rotation[2, 0] * px + rotation[2, 1] * py + rotation[2, 2] * pz + translation[2]
        r = np.sqrt(x * x + y * y + z * z)
        if r < near_r or r > far_r:
            continue
        e = int((np.arcsin(z / r) + el_limit) / el_step)
        if e < low or e > high:
            continue
        a = int((np.arctan2(y, x) + np.pi) * az_scale) % az_bins
        seen = near[e, a]
        margin = m0 + m1 * r
        if seen == np.inf:
            if z > 0.0:  # no return above the horizon: the sky (below it, returns were cropped)
                free[p] += 1
        elif seen > r + margin:
            free[p] += 1
        elif seen >= r - margin:
            hits[p] += 1


class RangeImage:
    """One scan's nearest returns by direction, in its sensor frame."""

    def __init__(self, points: np.ndarray) -> None:
        self.near, self.low, self.high = _images(
            np.ascontiguousarray(points, np.float64),
            AZIMUTH_BINS,
            ELEVATION_STEP,
            ELEVATION_LIMIT,
            _ELEVATION_BINS,
        )


class Visibility:
    """Hit and free counts of a growing cloud of voxel points (one per voxel, in its own frame)."""

    def __init__(self) -> None:
        self.hits = np.zeros(0, np.int32)
        self.free = np.zeros(0, np.int32)

    def grow(self, count: int) -> None:
        """Room for `count` more points, appended to the cloud."""
        self.hits = np.concatenate([self.hits, np.zeros(count, np.int32)])
        self.free = np.concatenate([self.free, np.zeros(count, np.int32)])

    def observe(
        self, image: RangeImage, points: np.ndarray, to_scan: np.ndarray, start: int = 0
    ) -> None:
        """Count what the scan of `image` says of `points` (the cloud's from index `start` on);
        `to_scan` maps their frame into the scan's sensor frame."""
        _count(
            image.near,
            image.low,
            image.high,
            points[start:],
            np.ascontiguousarray(to_scan[:3, :3]),
            np.ascontiguousarray(to_scan[:3, 3]),
            ELEVATION_STEP,
            ELEVATION_LIMIT,
            self.hits[start:],
            self.free[start:],
            NEAR,
            FAR,
            MARGIN,
            MARGIN_PER_METRE,
        )

    def kept(self) -> np.ndarray:
        """The points that are not transient: not seen through far more often than hit."""
        return ~((self.free >= MIN_FREE) & (self.free > FREE_RATIO * self.hits))
