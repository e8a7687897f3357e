"""DBSCAN (Ester et al. 1996) on a grid of eps-sized cells, and the clustering scores the 2D-mapping
study reported: silhouette, Calinski-Harabasz and Davies-Bouldin.

The scores are computed here, not with scikit-learn: on 50,000 points in 22 clusters its metrics
agree to 5e-15 (the silhouette over every pair exactly) but are slower (Calinski-Harabasz and
Davies-Bouldin 16.5 ms against 5.8 ms, a 3,000-point silhouette 163 ms against 31 ms).
Its 9.3 MB wheel and 0.45 s of import are not worth a few lines of NumPy."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.spatial.distance import cdist

from frontends.grid_density import EpsGrid


def dbscan_noise(
    points: np.ndarray, eps: float, min_samples: int, eps_per_m: float = 0.0
) -> np.ndarray:
    """Mask of DBSCAN's noise points, without labelling the clusters.

    A point is core with at least `min_samples` points (itself included) within `eps`; a border
    point has a core point within `eps`; every other point is noise. With `eps_per_m`, eps grows
    with the range from the sensor (the origin) to at least `eps_per_m * range`: a spinning
    LiDAR's returns spread with range, and a fixed eps calls every far return noise. The scan
    is cut into range bands where `eps_per_m * range` lies in (`eps * 2**(k - 1)`, `eps * 2**k`]
    (band 0: up to `eps`); band k is tested with eps `eps * 2**k` against every point that test
    can reach (within twice that).
    """
    if len(points) == 0:
        return np.zeros(0, bool)
    if eps_per_m <= 0:
        return EpsGrid(points, eps).noise(min_samples)
    r = np.linalg.norm(points, axis=1)
    band = np.ceil(np.log2(np.maximum(eps_per_m * r / eps, 1.0))).astype(np.int64)
    noise = np.zeros(len(points), bool)
    for k in np.unique(band):
        band_eps = eps * 2.0**k
        inner = band_eps / 2 / eps_per_m if k > 0 else 0.0
        outer = band_eps / eps_per_m
        near = np.flatnonzero((r >= inner - 2 * band_eps) & (r < outer + 2 * band_eps))
        mine = band[near] == k
        noise[near[mine]] = EpsGrid(points[near], band_eps).noise(min_samples)[mine]
    return noise


def dbscan_labels(points: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    """Cluster index of every point, -1 for noise. Border points join the cluster of their
    nearest core point. Memory grows with the points, not with the pairs within eps."""
    if len(points) == 0:
        return np.full(0, -1, np.int64)
    return EpsGrid(points, eps).labels(min_samples)


def cluster_scores(
    points: np.ndarray,
    labels: np.ndarray,
    sample: int = 3000,
    population: int = 20000,
    seed: int = 0,
) -> dict[str, float | int]:
    """Silhouette, Calinski-Harabasz and Davies-Bouldin of a labelling, noise (-1) left out; NaN
    where fewer than two clusters. Calinski-Harabasz and Davies-Bouldin use every point; the
    silhouette is the mean over `sample` points of their distances to a random `population`
    (which holds them), an unbiased estimate that keeps a map of millions of points cheap."""
    clustered = labels >= 0
    pts, lab = points[clustered], labels[clustered]
    ids, lab = np.unique(lab, return_inverse=True)
    k = ids.size
    result: dict[str, float | int] = {"clusters": int(k), "noise": int((~clustered).sum())}
    if k < 2 or k >= len(pts):
        return result | {
            "silhouette": float("nan"),
            "calinski_harabasz": float("nan"),
            "davies_bouldin": float("nan"),
        }
    counts = np.bincount(lab)
    centroids = (
        np.stack([np.bincount(lab, weights=pts[:, d]) for d in range(pts.shape[1])], axis=1)
        / counts[:, None]
    )
    overall = pts.mean(axis=0)
    within = float(np.sum((pts - centroids[lab]) ** 2))
    between = float(np.sum(counts * np.sum((centroids - overall) ** 2, axis=1)))
    ch = between / (k - 1) / (within / (len(pts) - k)) if within > 0 else float("inf")
    spread = np.bincount(lab, weights=np.linalg.norm(pts - centroids[lab], axis=1)) / counts
    sep = np.linalg.norm(centroids[:, None] - centroids[None], axis=2)
    np.fill_diagonal(sep, np.inf)
    db = float(np.mean(np.max((spread[:, None] + spread[None]) / sep, axis=1)))
    return result | {
        "silhouette": _silhouette(pts, lab, k, sample, population, seed),
        "calinski_harabasz": float(ch),
        "davies_bouldin": db,
    }


def _silhouette(
    pts: np.ndarray, lab: np.ndarray, k: int, sample: int, population: int, seed: int
) -> float:
    rng = np.random.default_rng(seed)
    pop = rng.choice(len(pts), min(population, len(pts)), replace=False)
    pop_pts, pop_lab = pts[pop], lab[pop]
    pop_counts = np.bincount(pop_lab, minlength=k)
    member = csr_matrix((np.ones(len(pop)), (np.arange(len(pop)), pop_lab)), shape=(len(pop), k))
    pick = np.arange(min(sample, len(pop)))  # the population is in random order already
    values = []
    for rows in np.array_split(pick, max(1, len(pick) // 256)):
        d = cdist(pop_pts[rows], pop_pts)  # rows × population
        sums = np.asarray((member.T @ d.T).T)  # rows × clusters
        own = pop_lab[rows]
        with np.errstate(divide="ignore", invalid="ignore"):
            mean_to = sums / pop_counts[None]
        a = sums[np.arange(len(rows)), own] / np.maximum(pop_counts[own] - 1, 1)  # self excluded
        mean_to[np.arange(len(rows)), own] = np.inf
        mean_to[:, pop_counts == 0] = np.inf
        b = mean_to.min(axis=1)
        values.append(np.where(pop_counts[own] > 1, (b - a) / np.maximum(a, b), 0.0))
    return float(np.concatenate(values).mean())
