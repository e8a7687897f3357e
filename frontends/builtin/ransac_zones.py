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
        members = order[starts[z] : starts[z + 1]]
        if members.size < min_points:
            continue
        cand = ground_candidates(p, members, gate)
        if cand.size < min_points:
            continue
        plane = ransac_plane(p, cand, distance, min_nz, probability, iterations, sample)
        if np.isnan(plane[0]):
            continue
        inliers = inliers_of(p, cand, plane, distance)
        if inliers.size >= 3:
            fitted = fitted_plane(p, inliers)
            if fitted[2] >= min_nz:
                plane = fitted
        planes[z, 0], planes[z, 1], planes[z, 2], planes[z, 3] = plane
    return planes


@njit(cache=True, nogil=True)
def ground_candidates(p, members, gate):  # pragma: no cover - compiled
    """The zone's points less than `gate` above its lowest returns (the 5th height percentile)."""
    heights = np.empty(members.size)
    for k in range(members.size):
        heights[k] = p[members[k], 2]
    kth = int(0.05 * (members.size - 1))
    low = np.partition(heights, kth)[kth]
    return members[heights < low + gate]


@njit(cache=True, nogil=True)
def ransac_plane(
    p, cand, distance, min_nz, probability, iterations, sample
):  # pragma: no cover - compiled
    """The plane through three random candidates, under the tilt limit, that has the most inliers
    among about `sample` of them; NaN when no hypothesis has one. The iteration count shrinks as
    the best inlier ratio grows."""
    m = cand.size
    step = max(1, m // sample)
    scored = (m + step - 1) // step
    best = 0
    plane = (np.nan, np.nan, np.nan, np.nan)
    needed = iterations
    it = 0
    while it < needed and it < iterations:
        it += 1
        i0 = cand[np.random.randint(m)]
        i1 = cand[np.random.randint(m)]
        i2 = cand[np.random.randint(m)]
        hypothesis = plane_through(p, i0, i1, i2)
        if np.isnan(hypothesis[0]) or hypothesis[2] < min_nz:
            continue
        count = 0
        for k in range(0, m, step):
            if is_inlier(p, cand[k], hypothesis, distance):
                count += 1
        if count > best:
            best = count
            plane = hypothesis
            needed = iterations_for(count / scored, probability)
    return plane


@njit(cache=True, nogil=True)
def plane_through(p, i0, i1, i2):  # pragma: no cover - compiled
    """(n_x, n_y, n_z, d) of the plane through three points, its normal pointing up; NaN when
    they are (nearly) on one line."""
    ux, uy, uz = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    vx, vy, vz = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    if norm < 1e-9:
        return np.nan, np.nan, np.nan, np.nan
    if nz < 0:
        norm = -norm
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    return nx, ny, nz, -(nx * p[i0, 0] + ny * p[i0, 1] + nz * p[i0, 2])


@njit(cache=True, nogil=True)
def iterations_for(inlier_ratio, probability):  # pragma: no cover - compiled
    """Draws of three points that find an all-inlier triple with `probability`."""
    if inlier_ratio >= 1.0:
        return 0
    return int(np.ceil(np.log(1 - probability) / np.log(1 - inlier_ratio**3)))


@njit(cache=True, nogil=True)
def is_inlier(p, j, plane, distance):  # pragma: no cover - compiled
    """Point j is closer than `distance` to the plane."""
    nx, ny, nz, d = plane
    return abs(nx * p[j, 0] + ny * p[j, 1] + nz * p[j, 2] + d) < distance


@njit(cache=True, nogil=True)
def inliers_of(p, cand, plane, distance):  # pragma: no cover - compiled
    """The candidates closer than `distance` to the plane, in their order."""
    near = np.empty(cand.size, np.bool_)
    for k in range(cand.size):
        near[k] = is_inlier(p, cand[k], plane, distance)
    return cand[near]


@njit(cache=True, nogil=True)
def fitted_plane(p, points):  # pragma: no cover - compiled
    """Least squares: the plane through the points' centroid whose normal, pointing up, is their
    least-variance direction."""
    cx = cy = cz = 0.0
    for j in points:
        cx += p[j, 0]
        cy += p[j, 1]
        cz += p[j, 2]
    cx, cy, cz = cx / points.size, cy / points.size, cz / points.size
    cov = np.zeros((3, 3))
    for j in points:
        dx, dy, dz = p[j, 0] - cx, p[j, 1] - cy, p[j, 2] - cz
        cov[0, 0] += dx * dx
        cov[0, 1] += dx * dy
        cov[0, 2] += dx * dz
        cov[1, 1] += dy * dy
        cov[1, 2] += dy * dz
        cov[2, 2] += dz * dz
    cov[1, 0], cov[2, 0], cov[2, 1] = cov[0, 1], cov[0, 2], cov[1, 2]
    _, v = np.linalg.eigh(cov)
    n = v[:, 0].copy()
    if n[2] < 0:
        n = -n
    return n[0], n[1], n[2], -(n[0] * cx + n[1] * cy + n[2] * cz)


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
