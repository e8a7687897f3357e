"""Voxel keys and an open-addressing hash table on numpy arrays, compiled with numba: what the
Gaussian map and the per-scan voxel sampling share."""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY = np.int64(-1)
OFFSET = 1 << 20  # voxel indices are packed as three 21-bit fields


@njit(cache=True, nogil=True)
def key(x, y, z, inv):  # pragma: no cover - compiled
    ix = np.int64(np.floor(x * inv)) + OFFSET
    iy = np.int64(np.floor(y * inv)) + OFFSET
    iz = np.int64(np.floor(z * inv)) + OFFSET
    return (ix << 42) | (iy << 21) | iz


@njit(cache=True, nogil=True)
def probe(keys, key):  # pragma: no cover - compiled
    """Table position holding `key`, or the empty position where it would go."""
    mask = keys.shape[0] - 1
    h = np.uint64(key)  # splitmix64's finaliser: every key bit reaches the low bits we keep
    h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    h = h ^ (h >> np.uint64(31))
    i = np.int64(h & np.uint64(mask))
    while keys[i] != EMPTY and keys[i] != key:
        i = (i + 1) & mask
    return i


@njit(cache=True, nogil=True)
def _insert_new(points, inv, keys):  # pragma: no cover - compiled
    """Indices of the points whose voxel is not yet in `keys` (the first of each), entered."""
    out = np.empty(points.shape[0], np.int64)
    m = 0
    for p in range(points.shape[0]):
        k = key(points[p, 0], points[p, 1], points[p, 2], inv)
        i = probe(keys, k)
        if keys[i] == EMPTY:
            keys[i] = k
            out[m] = p
            m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _rehash(old, new):  # pragma: no cover - compiled
    for k in old:
        if k != EMPTY:
            new[probe(new, k)] = k


class VoxelSet:
    """The voxels seen so far, growing as points come: `add` keeps the first point of every
    voxel not seen before, so a cloud built scan by scan needs no re-thinning."""

    def __init__(self, voxel: float, capacity: int = 1 << 16) -> None:
        self.inv = 1.0 / voxel
        self.keys = np.full(_table_size(capacity), EMPTY, np.int64)
        self.count = 0

    def add(self, points: np.ndarray) -> np.ndarray:
        """Indices (in point order) of the points that open a new voxel."""
        if 2 * (self.count + points.shape[0]) >= self.keys.shape[0]:  # at most half full
            grown = np.full(_table_size(self.count + points.shape[0]), EMPTY, np.int64)
            _rehash(self.keys, grown)
            self.keys = grown
        new = _insert_new(np.ascontiguousarray(points, np.float64), self.inv, self.keys)
        self.count += new.shape[0]
        return new


def _table_size(entries: int) -> int:
    """A power of two over twice the entries: linear probing stays short."""
    return 1 << (2 * max(entries, 1) + 1).bit_length()  # integer log2, rounded up


def first_in_voxel(points: np.ndarray, voxel: float) -> np.ndarray:
    """Indices of the first point of each `voxel`-sized cell, in point order: an even spread of
    a scan at the cost of one pass (no averaging, so every kept point is a real return)."""
    return VoxelSet(voxel, points.shape[0]).add(points)
