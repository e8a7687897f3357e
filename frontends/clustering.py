"""DBSCAN (Ester et al. 1996) on a KD-tree, and the clustering scores the 2D-mapping study reported:
silhouette, Calinski-Harabasz and Davies-Bouldin."""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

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


def dbscan_labels(
    points: np.ndarray, eps: float, min_samples: int, workers: int = -1
) -> np.ndarray:
    """Cluster index of every point, -1 for noise. Border points join the cluster of their
    nearest core point."""
    labels = np.full(len(points), -1, np.int64)
    if len(points) == 0:
        return labels
    core = EpsGrid(points, eps).core(min_samples)
    core_idx = np.flatnonzero(core)
    if core_idx.size == 0:
        return labels
    core_tree = cKDTree(points[core_idx])
    graph = core_tree.sparse_distance_matrix(core_tree, eps, output_type="coo_matrix")
    _, component = connected_components(graph, directed=False)
    labels[core_idx] = component
    rest = np.flatnonzero(~core)
    if rest.size:
        d, nearest = core_tree.query(points[rest], k=1, distance_upper_bound=eps, workers=workers)
        near = np.isfinite(d)
        labels[rest[near]] = component[nearest[near]]
    return labels


def cluster_scores(
    points: np.ndarray, labels: np.ndarray, sample: int = 3000, seed: int = 0
) -> dict[str, float | int]:
    """Silhouette (on a sample of at most `sample` points), Calinski-Harabasz and Davies-Bouldin
    of a labelling, noise (-1) left out; NaN where fewer than two clusters."""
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
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(pts), min(sample, len(pts)), replace=False)
    d = np.linalg.norm(pts[pick][:, None] - pts[None], axis=2)  # sample × all
    mean_to = np.stack([np.bincount(lab, weights=row, minlength=k) for row in d]) / counts[None]
    own = lab[pick]
    a = (
        mean_to[np.arange(len(pick)), own] * counts[own] / np.maximum(counts[own] - 1, 1)
    )  # self excluded
    mean_to[np.arange(len(pick)), own] = np.inf
    b = mean_to.min(axis=1)
    s = np.where(counts[own] > 1, (b - a) / np.maximum(a, b), 0.0)
    return result | {
        "silhouette": float(s.mean()),
        "calinski_harabasz": float(ch),
        "davies_bouldin": db,
    }
