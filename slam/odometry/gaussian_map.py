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

from slam.geometry.so3 import so3_exp, so3_log
from slam.geometry.voxel_hash import EMPTY as _EMPTY
from slam.geometry.voxel_hash import key as _key
from slam.geometry.voxel_hash import probe as _probe
from slam.odometry.degeneracy import adjoint

_FREE = 1.0  # m^-2: the information along a voxel's extended axes
_BLOCKS = 16  # partial sums of the normal equations: less round-off than one running sum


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
def _refresh(count, s1, s2, mean, info, fresh, touched, n_touched, min_points, floor, thin):
    """Mean and information of the touched voxels: along each principal axis thinner than
    `thin` (a plane's normal, a pole's cross-section) the inverse variance, with a `floor`;
    along the others (a plane's extent, a cloud of leaves) almost nothing, so that a point is
    not pulled towards its voxel's centre along a surface. A voxel is recomputed only once its
    count has grown by a quarter since the last time (`fresh`): its statistics barely move."""  # noqa: D401
    cov = np.empty((3, 3))
    for k in range(n_touched):
        s = touched[k]
        n = count[s]
        if n < min_points or n < 1.25 * fresh[s]:
            continue
        fresh[s] = n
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
        for e in range(3):
            w[e] = 1.0 / max(w[e], floor) if w[e] < thin else _FREE
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for e in range(3):
                    acc += v[a, e] * v[b, e] * w[e]
                info[s, a, b] = acc


@njit(cache=True, nogil=True)
def _normal_equations(
    points, rot, trans, keys, slots, count, mean, info, inv, min_points, c2, seen
):
    """Gauss-Newton system for a left perturbation (rotation, translation) in the map frame:
    q = exp(d) (R p + t), so dq/d(rotation) = -[q]x and dq/d(translation) = I. The points are
    summed in blocks on one thread: on two shared cores a thread pool cost far more in waiting
    than the split saved. `seen` (N, 2): each point's voxel key and slot (-1: none) at the last
    step, updated; a step moves the points by millimetres, so most skip the hash probe."""  # noqa: D401
    n = points.shape[0]
    blocks = min(_BLOCKS, max(n, 1))
    hs = np.zeros((blocks, 6, 6))
    gs = np.zeros((blocks, 6))
    used = 0
    for k in range(blocks):
        used += _block_equations(
            points, k * n // blocks, (k + 1) * n // blocks, rot, trans, keys, slots, count,
            mean, info, inv, min_points, c2, seen, hs[k], gs[k],
        )  # fmt: skip
    return hs.sum(axis=0), gs.sum(axis=0), used


@njit(cache=True, nogil=True)
def _block_equations(
    points, start, stop, rot, trans, keys, slots, count, mean, info, inv, min_points, c2, seen,
    h, g,
):  # fmt: skip
    """Add the points [start, stop) to h and g; returns how many had a voxel Gaussian."""  # noqa: D401
    used = 0
    b = np.empty((3, 3))  # -[q]x
    ob = np.empty((3, 3))  # info @ b
    q = np.empty(3)
    r = np.empty(3)
    orr = np.empty(3)
    for p in range(start, stop):
        for a in range(3):
            q[a] = rot[a, 0] * points[p, 0] + rot[a, 1] * points[p, 1] + rot[a, 2] * points[p, 2]
            q[a] += trans[a]
        voxel = _key(q[0], q[1], q[2], inv)
        if voxel != seen[p, 0]:
            i = _probe(keys, voxel)
            seen[p, 0] = voxel
            seen[p, 1] = -1 if keys[i] == _EMPTY else slots[i]
        s = seen[p, 1]
        if s < 0 or count[s] < min_points:
            continue
        for a in range(3):
            r[a] = q[a] - mean[s, a]
        d2 = 0.0
        for a in range(3):
            acc = 0.0
            for c in range(3):
                acc += info[s, a, c] * r[c]
            orr[a] = acc
            d2 += r[a] * acc
        w = 1.0 / (1.0 + d2 / c2)  # Cauchy: far points barely pull
        b[0, 0], b[0, 1], b[0, 2] = 0.0, q[2], -q[1]
        b[1, 0], b[1, 1], b[1, 2] = -q[2], 0.0, q[0]
        b[2, 0], b[2, 1], b[2, 2] = q[1], -q[0], 0.0
        for a in range(3):
            for c in range(3):
                ob[a, c] = (
                    info[s, a, 0] * b[0, c] + info[s, a, 1] * b[1, c] + info[s, a, 2] * b[2, c]
                )
        for a in range(3):
            for c in range(3):
                btob = b[0, a] * ob[0, c] + b[1, a] * ob[1, c] + b[2, a] * ob[2, c]
                h[a, c] += w * btob
                h[a, 3 + c] += w * ob[c, a]
                h[3 + a, c] += w * ob[a, c]
                h[3 + a, 3 + c] += w * info[s, a, c]
            g[a] += w * (b[0, a] * orr[0] + b[1, a] * orr[1] + b[2, a] * orr[2])
            g[3 + a] += w * orr[a]
        used += 1
    return used


def _exp(delta: np.ndarray) -> np.ndarray:
    """SE(3) exponential for a small (rotation, translation) step, as a 4x4 matrix."""
    out = np.eye(4)
    out[:3, :3] = so3_exp(np.ascontiguousarray(delta[:3]))
    out[:3, 3] = delta[3:]
    return out


@dataclass
class MotionPrior:
    """The predicted pose (sensor to map) and how far the scan may move the estimate from it:
    sigmas per axis, isotropic for rotation; for translation isotropic too, or `sigma_lateral`
    across the `forward` axis (map frame) where a wheeled vehicle cannot slide."""

    pose: np.ndarray  # 4x4
    sigma_rotation: float  # rad
    sigma_translation: float  # m
    sigma_lateral: float | None = None  # m, sideways and up
    forward: np.ndarray | None = None  # unit, map frame

    def weight(self) -> np.ndarray:
        """6x6 information of the residual (rotation vector, translation)."""
        out = np.zeros((6, 6))
        out[:3, :3] = np.eye(3) * self.sigma_rotation**-2
        out[3:, 3:] = np.eye(3) * self.sigma_translation**-2
        if self.sigma_lateral is not None and self.forward is not None:
            along = np.outer(self.forward, self.forward)
            out[3:, 3:] = along * self.sigma_translation**-2 + (np.eye(3) - along) * (
                self.sigma_lateral**-2
            )
        return out

    def added_to(
        self, h: np.ndarray, g: np.ndarray, pose: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The normal equations with the prior's term, for the left perturbation of `pose`:
        residual (rotation vector of R R_p^T, t - t_p), whose Jacobian is [[I, 0], [-[t]x, I]]."""
        error = np.r_[
            so3_log(np.ascontiguousarray(pose[:3, :3] @ self.pose[:3, :3].T)),
            pose[:3, 3] - self.pose[:3, 3],
        ]
        back = np.eye(4)
        back[:3, 3] = -pose[:3, 3]
        jacobian = adjoint(back)  # [[I, 0], [-[t]x, I]]
        jw = jacobian.T @ self.weight()
        return h + jw @ jacobian, g + jw @ error


@dataclass
class Alignment:
    pose: np.ndarray  # 4x4
    information: np.ndarray  # 6x6 Gauss-Newton Hessian (map-frame rotation, translation)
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
        thin: float = 1 / 32,
        capacity: int = 1 << 16,
    ) -> None:
        self.voxel = voxel
        self.inv = 1.0 / voxel
        self.radius = radius
        self.min_points = min_points
        self.floor = noise**2
        self.thin = thin * voxel**2  # of the voxel's squared size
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
        self.fresh = np.zeros(capacity)  # count at the last refresh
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
            self.count, self.s1, self.s2, self.mean, self.info, self.fresh, touched, n,
            self.min_points, self.floor, self.thin,
        )  # fmt: skip
        self.scans += 1
        if self.scans % 50 == 0:
            self._rebuild(position, room=0)

    def _per_voxel(self) -> tuple[np.ndarray, ...]:
        """The arrays a rebuild carries over for the voxels it keeps (the table's own now)."""
        return (self.count, self.s1, self.s2, self.mean, self.info, self.fresh)

    def _rebuild(self, position: np.ndarray, room: int) -> None:
        """Keep the voxels within `radius` of `position`, in a table with room to spare: the
        same table where it has room (every 50 scans), a twice larger one where not."""
        n = self.used
        centre = self.s1[:n] / np.maximum(self.count[:n, None], 1)
        keep = np.flatnonzero(np.linalg.norm(centre - position, axis=1) <= self.radius)
        full = self.keys != _EMPTY
        key_of = np.empty(n, np.int64)
        key_of[self.slots[full]] = self.keys[full]
        capacity = self.count.shape[0]
        while capacity < 2 * (keep.size + room):
            capacity *= 2
        kept = [a[keep] for a in self._per_voxel()]
        if capacity == self.count.shape[0]:
            for a in self._per_voxel():
                a[:n] = 0.0
            self.keys[:] = _EMPTY
            self.slots[:] = 0
            self.stamp[:n] = -1
        else:
            self._allocate(capacity)
        m = keep.size
        for new, values in zip(self._per_voxel(), kept, strict=True):
            new[:m] = values
        _reinsert(self.keys, self.slots, key_of[keep])
        self.used = m

    def align(
        self,
        points: np.ndarray,
        guess: np.ndarray,
        iterations: int = 15,
        kernel: float = 3.0,
        prior: MotionPrior | None = None,
    ) -> Alignment:
        """Gauss-Newton from `guess` (sensor to map) on the points' Mahalanobis distances, and on
        the distance to the `prior` pose where one is given. The returned information is the
        points' alone: it says what the scan constrained."""
        pose = np.array(guess, dtype=np.float64)
        pts = np.ascontiguousarray(points, dtype=np.float64)
        h = np.zeros((6, 6))
        seen = np.full((pts.shape[0], 2), _EMPTY, np.int64)
        used = done = 0
        while done < iterations:
            done += 1
            h, g, used = _normal_equations(
                pts, np.ascontiguousarray(pose[:3, :3]), pose[:3, 3].copy(), self.keys,
                self.slots, self.count, self.mean, self.info, self.inv, self.min_points,
                kernel**2, seen,
            )  # fmt: skip
            if used < 6:
                break
            hp, gp = (h, g) if prior is None else prior.added_to(h, g, pose)
            delta = np.linalg.solve(hp + 1e-9 * np.eye(6), -gp)
            pose = _exp(delta) @ pose
            if np.linalg.norm(delta[:3]) < 1e-5 and np.linalg.norm(delta[3:]) < 1e-4:
                break
        return Alignment(pose, h, used, done)


@njit(cache=True, nogil=True)
def _reinsert(keys, slots, voxel_keys):  # pragma: no cover - compiled
    for s in range(voxel_keys.shape[0]):
        i = _probe(keys, voxel_keys[s])
        keys[i] = voxel_keys[s]
        slots[i] = s
