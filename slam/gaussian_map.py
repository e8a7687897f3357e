"""A local map of voxel Gaussians, and the scan-to-map refinement that uses it (NDT-style).

KISS-ICP's point-to-point matching on sparse voxel samples is robust but not precise: in a solar
row it slips along the corridor and turns by degrees where the panels and poles leave only a
few constraints. Here every voxel keeps the mean and covariance of the points that fell in it, and
a scan is aligned by Gauss-Newton on the Mahalanobis distance of its points to their voxel's
Gaussian. Flat structure (panels, ground) gives voxels thin along their normal, hence firm
constraints; vegetation, a porous cloud, gives round voxels that weigh ~50x less, so the scan
matcher leans on what does not move. The 6x6 information of the solution says which directions
the scan constrained.

Compiled with numba; the hash table is open addressing on numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

_EMPTY = np.int64(-1)
_OFFSET = 1 << 20  # voxel indices are packed as three 21-bit fields


@njit(cache=True, nogil=True)
def _key(x, y, z, inv):  # pragma: no cover - compiled
    ix = np.int64(np.floor(x * inv)) + _OFFSET
    iy = np.int64(np.floor(y * inv)) + _OFFSET
    iz = np.int64(np.floor(z * inv)) + _OFFSET
    return (ix << 42) | (iy << 21) | iz


@njit(cache=True, nogil=True)
def _probe(keys, key):  # pragma: no cover - compiled
    """Table position holding `key`, or the empty position where it would go."""
    mask = keys.shape[0] - 1
    h = (key * np.int64(-7046029254386353131)) >> 20  # multiplicative hash
    i = h & mask
    while keys[i] != _EMPTY and keys[i] != key:
        i = (i + 1) & mask
    return i


@njit(cache=True, nogil=True)
def _accumulate(keys, slots, count, s1, s2, stamp, scan, touched, points, inv, n_used):
    """Add world points to their voxels; returns the new voxel count and the touched count."""  # noqa
    n_touched = 0
    for p in range(points.shape[0]):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        key = _key(x, y, z, inv)
        i = _probe(keys, key)
        if keys[i] == _EMPTY:
            if n_used >= count.shape[0]:
                continue  # full: the caller grows the map before the next scan
            keys[i] = key
            slots[i] = n_used
            n_used += 1
        s = slots[i]
        if stamp[s] != scan:
            stamp[s] = scan
            touched[n_touched] = s
            n_touched += 1
        count[s] += 1
        s1[s, 0] += x
        s1[s, 1] += y
        s1[s, 2] += z
        s2[s, 0] += x * x
        s2[s, 1] += x * y
        s2[s, 2] += x * z
        s2[s, 3] += y * y
        s2[s, 4] += y * z
        s2[s, 5] += z * z
    return n_used, n_touched


@njit(cache=True, nogil=True)
def _refresh(count, s1, s2, mean, info, touched, n_touched, min_points, floor, ratio):
    """Mean and information (regularized inverse covariance) of the touched voxels."""  # noqa: D401
    cov = np.empty((3, 3))
    for k in range(n_touched):
        s = touched[k]
        n = count[s]
        if n < min_points:
            continue
        m0, m1, m2 = s1[s, 0] / n, s1[s, 1] / n, s1[s, 2] / n
        mean[s, 0], mean[s, 1], mean[s, 2] = m0, m1, m2
        cov[0, 0] = s2[s, 0] / n - m0 * m0
        cov[0, 1] = s2[s, 1] / n - m0 * m1
        cov[0, 2] = s2[s, 2] / n - m0 * m2
        cov[1, 1] = s2[s, 3] / n - m1 * m1
        cov[1, 2] = s2[s, 4] / n - m1 * m2
        cov[2, 2] = s2[s, 5] / n - m2 * m2
        cov[1, 0], cov[2, 0], cov[2, 1] = cov[0, 1], cov[0, 2], cov[1, 2]
        w, v = np.linalg.eigh(cov)
        low = max(floor, ratio * w[2])
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for e in range(3):
                    acc += v[a, e] * v[b, e] / max(w[e], low)
                info[s, a, b] = acc


@njit(cache=True, nogil=True)
def _subsample(points, inv, keys):  # pragma: no cover - compiled
    """Indices of the first point in each voxel (keys: a scratch table, all empty)."""
    out = np.empty(points.shape[0], np.int64)
    m = 0
    for p in range(points.shape[0]):
        key = _key(points[p, 0], points[p, 1], points[p, 2], inv)
        i = _probe(keys, key)
        if keys[i] == _EMPTY:
            keys[i] = key
            out[m] = p
            m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _skew_mul(r, p):  # pragma: no cover - compiled
    """R [p]x as a 3x3 matrix."""
    out = np.empty((3, 3))
    for a in range(3):
        out[a, 0] = r[a, 1] * p[2] - r[a, 2] * p[1]
        out[a, 1] = r[a, 2] * p[0] - r[a, 0] * p[2]
        out[a, 2] = r[a, 0] * p[1] - r[a, 1] * p[0]
    return out


@njit(cache=True, nogil=True)
def _normal_equations(points, rot, trans, keys, slots, count, mean, info, inv, min_points, c2):
    """Gauss-Newton system for a right perturbation (rotation, translation) of the pose."""  # noqa
    h = np.zeros((6, 6))
    g = np.zeros(6)
    cost = 0.0
    used = 0
    j = np.empty((3, 6))
    q = np.empty(3)
    r = np.empty(3)
    for p in range(points.shape[0]):
        for a in range(3):
            q[a] = rot[a, 0] * points[p, 0] + rot[a, 1] * points[p, 1] + rot[a, 2] * points[p, 2]
            q[a] += trans[a]
        i = _probe(keys, _key(q[0], q[1], q[2], inv))
        if keys[i] == _EMPTY:
            continue
        s = slots[i]
        if count[s] < min_points:
            continue
        for a in range(3):
            r[a] = q[a] - mean[s, a]
        om = info[s]
        d2 = 0.0
        for a in range(3):
            for b in range(3):
                d2 += r[a] * om[a, b] * r[b]
        w = 1.0 / (1.0 + d2 / c2)  # Cauchy: far points barely pull
        rs = _skew_mul(rot, points[p])
        for a in range(3):
            for b in range(3):
                j[a, b] = -rs[a, b]
                j[a, 3 + b] = rot[a, b]
        oj = om @ j
        h += w * (j.T @ oj)
        g += w * (oj.T @ r)
        cost += c2 * np.log1p(d2 / c2)
        used += 1
    return h, g, cost, used


def _exp(delta: np.ndarray) -> np.ndarray:
    """SE(3) exponential for a small (rotation, translation) step, as a 4x4 matrix."""
    from scipy.spatial.transform import Rotation

    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(delta[:3]).as_matrix()
    out[:3, 3] = delta[3:]
    return out


@dataclass
class Alignment:
    pose: np.ndarray  # 4x4
    information: np.ndarray  # 6x6 Gauss-Newton Hessian at the solution (rotation, translation)
    used: int  # points with a voxel Gaussian
    iterations: int


class GaussianMap:
    """Voxel Gaussians around the sensor; voxels farther than `radius` are dropped now and then."""

    def __init__(
        self,
        voxel: float = 0.5,
        radius: float = 60.0,
        min_points: int = 6,
        noise: float = 0.02,
        flatness: float = 0.002,
        capacity: int = 1 << 16,
    ) -> None:
        self.voxel = voxel
        self.inv = 1.0 / voxel
        self.radius = radius
        self.min_points = min_points
        self.floor = noise**2
        self.ratio = flatness
        self._allocate(capacity)
        self.scans = 0

    def _allocate(self, capacity: int) -> None:
        self.keys = np.full(2 * capacity, _EMPTY, np.int64)
        self.slots = np.zeros(2 * capacity, np.int64)
        self.count = np.zeros(capacity)
        self.s1 = np.zeros((capacity, 3))
        self.s2 = np.zeros((capacity, 6))
        self.mean = np.zeros((capacity, 3))
        self.info = np.zeros((capacity, 3, 3))
        self.stamp = np.full(capacity, -1, np.int64)
        self.used = 0

    def __len__(self) -> int:
        return self.used

    def insert(self, points_world: np.ndarray, position: np.ndarray) -> None:
        """Add a scan already placed in the map frame; `position` is the sensor's."""
        if self.used + points_world.shape[0] > self.count.shape[0]:
            self._rebuild(position, room=points_world.shape[0])
        touched = np.empty(points_world.shape[0], np.int64)
        self.used, n = _accumulate(
            self.keys, self.slots, self.count, self.s1, self.s2, self.stamp, self.scans, touched,
            np.ascontiguousarray(points_world, dtype=np.float64), self.inv, self.used,
        )  # fmt: skip
        _refresh(
            self.count, self.s1, self.s2, self.mean, self.info, touched, n,
            self.min_points, self.floor, self.ratio,
        )  # fmt: skip
        self.scans += 1
        if self.scans % 50 == 0:
            self._rebuild(position, room=0)

    def _rebuild(self, position: np.ndarray, room: int) -> None:
        """Keep the voxels within `radius` of `position`, in a table with room to spare."""
        n = self.used
        centre = self.s1[:n] / np.maximum(self.count[:n, None], 1)
        keep = np.flatnonzero(np.linalg.norm(centre - position, axis=1) <= self.radius)
        old = (self.count[keep], self.s1[keep], self.s2[keep], self.mean[keep], self.info[keep])
        old_keys = self.keys[self.keys != _EMPTY]
        old_slots = self.slots[self.keys != _EMPTY]
        key_of = np.empty(n, np.int64)
        key_of[old_slots] = old_keys
        capacity = self.count.shape[0]
        while capacity < 2 * (keep.size + room):
            capacity *= 2
        self._allocate(capacity)
        m = keep.size
        self.count[:m], self.s1[:m], self.s2[:m], self.mean[:m], self.info[:m] = old
        _reinsert(self.keys, self.slots, key_of[keep])
        self.used = m

    def sample(self, points: np.ndarray, voxel: float) -> np.ndarray:
        """The first point of each `voxel`-sized cell: an even spread for registration."""
        scratch = np.full(1 << int(np.ceil(np.log2(2 * max(points.shape[0], 1) + 1))), _EMPTY)
        return points[_subsample(np.ascontiguousarray(points, np.float64), 1.0 / voxel, scratch)]

    def align(
        self, points: np.ndarray, guess: np.ndarray, iterations: int = 15, kernel: float = 3.0
    ) -> Alignment:
        """Gauss-Newton from `guess` (sensor to map) on the points' Mahalanobis distances."""
        pose = np.array(guess, dtype=np.float64)
        pts = np.ascontiguousarray(points, dtype=np.float64)
        h = np.zeros((6, 6))
        used = 0
        it = 0
        for it in range(1, iterations + 1):
            h, g, _, used = _normal_equations(
                pts, np.ascontiguousarray(pose[:3, :3]), pose[:3, 3].copy(), self.keys,
                self.slots, self.count, self.mean, self.info, self.inv, self.min_points,
                kernel**2,
            )  # fmt: skip
            if used < 6:
                break
            delta = np.linalg.solve(h + 1e-9 * np.eye(6), -g)
            pose = pose @ _exp(delta)
            if np.linalg.norm(delta[:3]) < 1e-6 and np.linalg.norm(delta[3:]) < 1e-5:
                break
        return Alignment(pose, h, used, it)


@njit(cache=True, nogil=True)
def _reinsert(keys, slots, voxel_keys):  # pragma: no cover - compiled
    for s in range(voxel_keys.shape[0]):
        i = _probe(keys, voxel_keys[s])
        keys[i] = voxel_keys[s]
        slots[i] = s
