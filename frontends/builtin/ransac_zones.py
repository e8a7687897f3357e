"""The compiled core of `ransac_ground`: polar zones, and one RANSAC ground plane per zone.

One pass assigns zones and sorts points into them (counting sort); then, per zone, hypotheses
from three random candidates under a tilt limit are scored on a strided subsample, the number of
iterations adapting to the best inlier ratio, and the winner is refined by least squares.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def zone_order(p, radii, sectors):  # pragma: no cover - compiled
    """(zone of each point, point indices sorted by zone, start of each zone in that order)."""
    n = p.shape[0]
    rings = radii.size
    zones = rings * sectors
    zone = np.empty(n, np.int64)
    count = np.zeros(zones + 1, np.int64)
    for i in range(n):
        r = np.sqrt(p[i, 0] ** 2 + p[i, 1] ** 2)
        ring = rings - 1
        for k in range(1, rings):
            if r < radii[k]:
                ring = k - 1
                break
        s = int((np.arctan2(p[i, 1], p[i, 0]) + np.pi) / (2 * np.pi) * sectors)
        if s >= sectors:
            s = sectors - 1
        zone[i] = ring * sectors + s
        count[zone[i] + 1] += 1
    starts = np.cumsum(count)
    fill = starts[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[zone[i]]] = i
        fill[zone[i]] += 1
    return zone, order, starts


@njit(cache=True, nogil=True)
def zone_planes(
    p, order, starts, gate, distance, min_nz, probability, iterations, sample, min_points, seed
):  # pragma: no cover - compiled
    """Per zone (n_x, n_y, n_z, d) of its ground plane n.p + d = 0, or NaN where none was found."""
    np.random.seed(seed)
    zones = starts.size - 1
    planes = np.full((zones, 4), np.nan)
    for z in range(zones):
        a, b = starts[z], starts[z + 1]
        n = b - a
        if n < min_points:
            continue
        heights = np.empty(n)
        for k in range(n):
            heights[k] = p[order[a + k], 2]
        kth = int(0.05 * (n - 1))
        low = np.partition(heights, kth)[kth]
        cand = np.empty(n, np.int64)
        m = 0
        for k in range(n):
            if heights[k] < low + gate:
                cand[m] = order[a + k]
                m += 1
        if m < min_points:
            continue
        step = max(1, m // sample)
        scored = (m + step - 1) // step
        best = 0
        bn = np.zeros(3)
        bd = 0.0
        needed = iterations
        it = 0
        while it < needed and it < iterations:
            it += 1
            i0 = cand[np.random.randint(m)]
            i1 = cand[np.random.randint(m)]
            i2 = cand[np.random.randint(m)]
            ux, uy, uz = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
            vx, vy, vz = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
            nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
            norm = np.sqrt(nx * nx + ny * ny + nz * nz)
            if norm < 1e-9:
                continue
            if nz < 0:
                norm = -norm
            nx, ny, nz = nx / norm, ny / norm, nz / norm
            if nz < min_nz:
                continue
            d = -(nx * p[i0, 0] + ny * p[i0, 1] + nz * p[i0, 2])
            count = 0
            for k in range(0, m, step):
                j = cand[k]
                if abs(nx * p[j, 0] + ny * p[j, 1] + nz * p[j, 2] + d) < distance:
                    count += 1
            if count > best:
                best = count
                bn[0], bn[1], bn[2] = nx, ny, nz
                bd = d
                ratio = count / scored
                if ratio >= 1.0:
                    needed = 0
                else:
                    needed = int(np.ceil(np.log(1 - probability) / np.log(1 - ratio**3)))
        if best == 0:
            continue
        # least squares on the inliers: the normal is the least-variance direction
        cx = cy = cz = 0.0
        k_in = 0
        for k in range(m):
            j = cand[k]
            if abs(bn[0] * p[j, 0] + bn[1] * p[j, 1] + bn[2] * p[j, 2] + bd) < distance:
                cx += p[j, 0]
                cy += p[j, 1]
                cz += p[j, 2]
                k_in += 1
        planes[z, 0], planes[z, 1], planes[z, 2], planes[z, 3] = bn[0], bn[1], bn[2], bd
        if k_in < 3:
            continue
        cx, cy, cz = cx / k_in, cy / k_in, cz / k_in
        cov = np.zeros((3, 3))
        for k in range(m):
            j = cand[k]
            if abs(bn[0] * p[j, 0] + bn[1] * p[j, 1] + bn[2] * p[j, 2] + bd) < distance:
                dx, dy, dz = p[j, 0] - cx, p[j, 1] - cy, p[j, 2] - cz
                cov[0, 0] += dx * dx
                cov[0, 1] += dx * dy
                cov[0, 2] += dx * dz
                cov[1, 1] += dy * dy
                cov[1, 2] += dy * dz
                cov[2, 2] += dz * dz
        cov[1, 0], cov[2, 0], cov[2, 1] = cov[0, 1], cov[0, 2], cov[1, 2]
        w, v = np.linalg.eigh(cov)
        rn = v[:, 0].copy()
        if rn[2] < 0:
            rn = -rn
        if rn[2] >= min_nz:
            planes[z, 0], planes[z, 1], planes[z, 2] = rn[0], rn[1], rn[2]
            planes[z, 3] = -(rn[0] * cx + rn[1] * cy + rn[2] * cz)
    return planes


@njit(cache=True, nogil=True)
def below_planes(p, zone, planes, distance):  # pragma: no cover - compiled
    """Points closer than `distance` to their zone's plane, or under it (zones without a plane: none)."""
    n = p.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        z = zone[i]
        if np.isnan(planes[z, 0]):
            continue
        h = planes[z, 0] * p[i, 0] + planes[z, 1] * p[i, 1] + planes[z, 2] * p[i, 2] + planes[z, 3]
        out[i] = h < distance
    return out
