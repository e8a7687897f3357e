"""Neighbour counting on a uniform grid of eps-sized cells, compiled with numba: a point is
compared only with the points of its 27 surrounding cells, and counting stops at what is asked
(`min_samples` neighbours, or one core point). This is what makes DBSCAN's noise test cheap."""

from __future__ import annotations

import numpy as np
from numba import config, njit, prange

# TBB is often too old where it is installed at all; OpenMP or numba's own pool always work.
config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]


@njit(cache=True, nogil=True)
def _cell_keys(points, eps):  # pragma: no cover - compiled
    """Linear cell index of every point in a grid of side eps over the points' bounding box."""
    n = points.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = points[0, d]
        hi[d] = points[0, d]
    for i in range(n):
        for d in range(3):
            v = points[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    inv = 1.0 / eps
    nx = int((hi[0] - lo[0]) * inv) + 1
    ny = int((hi[1] - lo[1]) * inv) + 1
    nz = int((hi[2] - lo[2]) * inv) + 1
    keys = np.empty(n, np.int64)
    for i in range(n):
        ix = int((points[i, 0] - lo[0]) * inv)
        iy = int((points[i, 1] - lo[1]) * inv)
        iz = int((points[i, 2] - lo[2]) * inv)
        keys[i] = ix + nx * (iy + ny * iz)
    return keys, nx, ny, nz


@njit(cache=True, nogil=True)
def _neighbour_cells(keys, nx, ny, nz):  # pragma: no cover - compiled
    """Index of each cell's 27 neighbours (-1 where empty), by one merge-like sweep over the
    sorted keys per (dy, dz) offset: the wanted keys grow with the cell's own."""
    n = keys.size
    table = np.full((n, 27), -1, np.int64)
    m = 0
    for dz in (-1, 0, 1):
        for dy in (-1, 0, 1):
            delta = nx * (dy + ny * dz)
            ptr = 0
            for c in range(n):
                k = keys[c]
                ix, iy, iz = k % nx, (k // nx) % ny, k // (nx * ny)
                jy, jz = iy + dy, iz + dz
                if jy < 0 or jy >= ny or jz < 0 or jz >= nz:
                    continue
                centre = k + delta
                while ptr < n and keys[ptr] < centre - 1:
                    ptr += 1
                q = ptr
                while q < n and keys[q] <= centre + 1:
                    dx = keys[q] - centre
                    if 0 <= ix + dx < nx:  # not wrapped into the next or previous row
                        table[c, m + dx + 1] = q
                    q += 1
            m += 3
    return table


@njit(cache=True, nogil=True, parallel=True)
def _count_at_least(
    p, cell, starts, table, eps2, wanted, candidate, query
):  # pragma: no cover - compiled
    """For each point i with query[i]: are there `wanted` points j with candidate[j] within eps?"""
    n = p.shape[0]
    out = np.zeros(n, np.bool_)
    for i in prange(n):
        if not query[i]:
            continue
        count = 0
        c = cell[i]
        for m in range(27):
            nb = table[c, m]
            if nb < 0:
                continue
            for j in range(starts[nb], starts[nb + 1]):
                if not candidate[j]:
                    continue
                d0 = p[i, 0] - p[j, 0]
                d1 = p[i, 1] - p[j, 1]
                d2 = p[i, 2] - p[j, 2]
                if d0 * d0 + d1 * d1 + d2 * d2 <= eps2:
                    count += 1
                    if count >= wanted:
                        break
            if count >= wanted:
                break
        out[i] = count >= wanted
    return out


@njit(cache=True, nogil=True, parallel=True)
def _noise(p, cell, starts, table, eps2, min_samples):  # pragma: no cover - compiled
    """DBSCAN noise in one call: core points first, then non-core points with no core in reach."""
    n = p.shape[0]
    everyone = np.ones(n, np.bool_)
    core = _count_at_least(p, cell, starts, table, eps2, min_samples, everyone, everyone)
    border = _count_at_least(p, cell, starts, table, eps2, 1, core, ~core)
    noise = np.empty(n, np.bool_)
    for i in prange(n):
        noise[i] = not core[i] and not border[i]
    return noise


@njit(cache=True, nogil=True)
def _root(parent, i):  # pragma: no cover - compiled
    """Union-find root, halving the path on the way."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, nogil=True)
def _core_components(p, core, eps):  # pragma: no cover - compiled
    """Connected components of the core points (joined within eps), on a grid of side
    eps/sqrt(3): the points of one cell are all within eps of each other, so a cell is one node,
    and two cells (at most two apart) are joined by the first pair found within eps; cells
    already joined are not compared at all. Returns a component root per point, -1 off core."""
    n = p.shape[0]
    side = eps / np.sqrt(3.0)
    lo = np.empty(3)
    for d in range(3):
        lo[d] = np.inf
    hi = np.full(3, -np.inf)
    for i in range(n):
        if core[i]:
            for d in range(3):
                lo[d] = min(lo[d], p[i, d])
                hi[d] = max(hi[d], p[i, d])
    out = np.full(n, -1, np.int64)
    if not np.isfinite(lo[0]):
        return out
    nx = int((hi[0] - lo[0]) / side) + 1
    ny = int((hi[1] - lo[1]) / side) + 1
    nz = int((hi[2] - lo[2]) / side) + 1
    idx = np.flatnonzero(core)
    keys = np.empty(idx.size, np.int64)
    for m in range(idx.size):
        i = idx[m]
        ix = int((p[i, 0] - lo[0]) / side)
        iy = int((p[i, 1] - lo[1]) / side)
        iz = int((p[i, 2] - lo[2]) / side)
        keys[m] = ix + nx * (iy + ny * iz)
    order = np.argsort(keys, kind="mergesort")
    members = idx[order]
    sorted_keys = keys[order]
    cells = 0
    starts = np.empty(idx.size + 1, np.int64)
    cell_keys = np.empty(idx.size, np.int64)
    for m in range(idx.size):
        if m == 0 or sorted_keys[m] != sorted_keys[m - 1]:
            starts[cells] = m
            cell_keys[cells] = sorted_keys[m]
            cells += 1
    starts[cells] = idx.size
    cell_keys = cell_keys[:cells]
    parent = np.arange(cells)
    eps2 = eps * eps * (1 + 1e-12)
    for c in range(cells):
        k = cell_keys[c]
        ix, iy, iz = k % nx, (k // nx) % ny, k // (nx * ny)
        for dz in range(-2, 3):
            for dy in range(-2, 3):
                for dx in range(-2, 3):
                    if dx + 5 * (dy + 5 * dz) <= 0:  # each pair of cells once
                        continue
                    jx, jy, jz = ix + dx, iy + dy, iz + dz
                    if jx < 0 or jx >= nx or jy < 0 or jy >= ny or jz < 0 or jz >= nz:
                        continue
                    other = np.searchsorted(cell_keys, jx + nx * (jy + ny * jz))
                    if other >= cells or cell_keys[other] != jx + nx * (jy + ny * jz):
                        continue
                    ra, rb = _root(parent, c), _root(parent, other)
                    if ra == rb:
                        continue
                    joined = False
                    for a in range(starts[c], starts[c + 1]):
                        pa = members[a]
                        for b in range(starts[other], starts[other + 1]):
                            pb = members[b]
                            d0 = p[pa, 0] - p[pb, 0]
                            d1 = p[pa, 1] - p[pb, 1]
                            d2 = p[pa, 2] - p[pb, 2]
                            if d0 * d0 + d1 * d1 + d2 * d2 <= eps2:
                                joined = True
                                break
                        if joined:
                            break
                    if joined:
                        parent[rb] = ra
    for c in range(cells):
        r = _root(parent, c)
        for a in range(starts[c], starts[c + 1]):
            out[members[a]] = r
    return out


@njit(cache=True, nogil=True, parallel=True)
def _borders(p, cell, starts, table, eps2, core, labels):  # pragma: no cover - compiled
    """Each non-core point takes the label of its nearest core point within eps (else -1)."""
    n = p.shape[0]
    out = labels.copy()
    for i in prange(n):
        if core[i]:
            continue
        best = eps2
        c = cell[i]
        for m in range(27):
            nb = table[c, m]
            if nb < 0:
                continue
            for j in range(starts[nb], starts[nb + 1]):
                if not core[j]:
                    continue
                d0 = p[i, 0] - p[j, 0]
                d1 = p[i, 1] - p[j, 1]
                d2 = p[i, 2] - p[j, 2]
                d = d0 * d0 + d1 * d1 + d2 * d2
                if d <= best:
                    best = d
                    out[i] = labels[j]
    return out


class EpsGrid:
    """Points sorted into cells of side `eps`, with each cell's 27 neighbours."""

    def __init__(self, points: np.ndarray, eps: float) -> None:
        key, nx, ny, nz = _cell_keys(np.ascontiguousarray(points, dtype=np.float64), float(eps))
        self.order = np.argsort(key, kind="stable")
        sorted_key = key[self.order]
        new_cell = np.r_[True, sorted_key[1:] != sorted_key[:-1]]
        first = np.flatnonzero(new_cell)
        self.keys = sorted_key[first]
        self.starts = np.r_[first, len(points)].astype(np.int64)
        self.cell = np.cumsum(new_cell) - 1
        self.points = np.ascontiguousarray(points[self.order], dtype=np.float64)
        self.table = _neighbour_cells(self.keys, nx, ny, nz)
        self.eps = float(eps)
        self.eps2 = eps * eps * (1 + 1e-12)

    def _original_order(self, sorted_values: np.ndarray) -> np.ndarray:
        out = np.empty_like(sorted_values)
        out[self.order] = sorted_values
        return out

    def _sorted_core(self, min_samples: int) -> np.ndarray:
        every = np.ones(len(self.order), np.bool_)
        return _count_at_least(
            self.points, self.cell, self.starts, self.table, self.eps2, min_samples, every, every
        )

    def noise(self, min_samples: int) -> np.ndarray:
        """DBSCAN's noise points (original order)."""
        return self._original_order(
            _noise(self.points, self.cell, self.starts, self.table, self.eps2, min_samples)
        )

    def labels(self, min_samples: int) -> np.ndarray:
        """DBSCAN's cluster of every point (original order), numbered 0.., -1 for noise."""
        core = self._sorted_core(min_samples)
        roots = _core_components(self.points, core, self.eps)
        roots = _borders(self.points, self.cell, self.starts, self.table, self.eps2, core, roots)
        clustered = roots >= 0
        roots[clustered] = np.unique(roots[clustered], return_inverse=True)[1]
        return self._original_order(roots)

    def core(self, min_samples: int) -> np.ndarray:
        """Per point (original order): at least `min_samples` points within eps, itself included."""
        return self._original_order(self._sorted_core(min_samples))
