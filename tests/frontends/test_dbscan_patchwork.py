from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from typer.testing import CliRunner

from frontends.class_labels import semantic_kitti_classes
from frontends.clustering import cluster_scores, dbscan_labels, dbscan_noise
from frontends.registry import get_filter
from slam.cli import app
from slam.io.records import Scan

from .lidar_walls import lidar_walls


def blobs(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.vstack(
        [
            rng.normal([0, 0, 0], 0.2, (1500, 3)),
            rng.normal([4, 0, 0], 0.3, (1500, 3)),
            rng.uniform(-6, 10, (300, 3)),
        ]
    )


def test_dbscan_noise_matches_open3d() -> None:
    pts = blobs()
    ours = dbscan_noise(pts, 0.3, 10)
    theirs = (
        np.asarray(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)).cluster_dbscan(0.3, 10))
        < 0
    )
    assert np.mean(ours == theirs) >= 0.999 and 250 < ours.sum() < 320
    keep = get_filter("dbscan", {"eps": 0.3, "min_samples": 10})(Scan(0.0, pts))
    np.testing.assert_array_equal(keep, ~ours)


def test_dbscan_semantics_by_hand() -> None:
    # five points in a line 0.1 apart, one 0.3 beyond the end, one far away
    pts = np.c_[[0, 0.1, 0.2, 0.3, 0.4, 0.7, 9.0], np.zeros(7), np.zeros(7)]
    noise = dbscan_noise(pts, eps=0.25, min_samples=4)  # core: >= 4 points (itself too) within 0.25
    # 0.1, 0.2, 0.3 are core; 0.0 and 0.4 have 3 each, but a core within eps: border;
    # 0.7 has only itself and no core within 0.25: noise, as is 9.0
    np.testing.assert_array_equal(noise, [False, False, False, False, False, True, True])
    labels = dbscan_labels(pts, 0.25, 4)
    assert labels[5] == labels[6] == -1 and len(set(labels[:5])) == 1


def brute_silhouette(pts: np.ndarray, labels: np.ndarray) -> float:
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    s = []
    for i in range(len(pts)):
        same = labels == labels[i]
        a = d[i, same & (np.arange(len(pts)) != i)].mean()
        b = min(d[i, labels == k].mean() for k in set(labels) - {labels[i]})
        s.append((b - a) / max(a, b))
    return float(np.mean(s))


def test_cluster_scores() -> None:
    rng = np.random.default_rng(1)
    pts = np.vstack(
        [
            rng.normal(0, 0.3, (60, 3)),
            rng.normal(5, 0.3, (60, 3)),
            rng.normal([0, 5, 0], 0.3, (60, 3)),
        ]
    )
    labels = np.repeat([0, 1, 2], 60)
    scores = cluster_scores(pts, labels, sample=1000)
    assert scores["clusters"] == 3
    assert scores["silhouette"] == pytest.approx(brute_silhouette(pts, labels), abs=1e-9)
    assert scores["calinski_harabasz"] > 100 and scores["davies_bouldin"] < 0.3
    mixed = cluster_scores(pts, rng.permutation(labels), sample=1000)
    assert mixed["silhouette"] < 0.1 and mixed["davies_bouldin"] > 1
    assert np.isnan(cluster_scores(pts, np.zeros(len(pts), int))["silhouette"])  # one cluster


def test_patchwork_removes_the_ground() -> None:
    rng = np.random.default_rng(2)
    r, a = rng.uniform(2, 30, 30000), rng.uniform(-np.pi, np.pi, 30000)
    ground = np.c_[r * np.cos(a), r * np.sin(a), rng.normal(-1.0, 0.01, 30000)]
    wall = np.c_[rng.uniform(-5, 5, 3000), np.full(3000, 8.0), rng.uniform(-0.5, 2, 3000)]
    scan = Scan(0.0, np.vstack([ground, wall]))
    keep = get_filter("patchwork", {"sensor_height": 1.0})(scan)
    assert 1 - keep[:30000].mean() > 0.9 and keep[30000:][wall[:, 2] > -0.5].mean() > 0.9


def test_semantic_kitti_labels_score(tmp_path: Path) -> None:
    seq = tmp_path / "sequences" / "08"
    (seq / "velodyne").mkdir(parents=True)
    (seq / "labels").mkdir()
    rng = np.random.default_rng(3)
    for i in range(2):
        r, a = rng.uniform(2, 20, 2000), rng.uniform(-np.pi, np.pi, 2000)
        ground = np.c_[r * np.cos(a), r * np.sin(a), np.full(2000, -1.73), np.zeros(2000)]
        car = np.c_[rng.uniform(4, 6, (400, 2)), rng.uniform(-1.4, 0, 400), np.zeros(400)]
        np.vstack([ground, car]).astype(np.float32).tofile(seq / "velodyne" / f"{i:06d}.bin")
        labels = np.r_[np.full(2000, 40), np.full(400, 10)].astype(np.uint32) | (
            7 << 16
        )  # instance ids above
        labels.tofile(seq / "labels" / f"{i:06d}.label")
    (seq / "times.txt").write_text("0.0\n0.1\n")
    assert semantic_kitti_classes(np.array([40 | (3 << 16), 70, 10], np.uint32)).tolist() == [
        1,
        2,
        0,
    ]
    result = CliRunner().invoke(
        app, ["score-filter", str(seq), "--filter", "ransac_ground", "--json"]
    )
    assert result.exit_code == 0, result.output
    import json

    classes = json.loads(result.output[result.output.index("{") :])["classes"]
    assert classes["ground"]["removed"] > 0.97 and classes["other"]["kept"] > 0.9


def _brute_banded_noise(pts: np.ndarray, eps: float, min_samples: int, per_m: float) -> np.ndarray:
    """The banded rule by definition: a point is tested with the least eps * 2**k reaching
    per_m * range, against the points within that, core if they have min_samples within it."""
    r = np.linalg.norm(pts, axis=1)
    band = np.ceil(np.log2(np.maximum(per_m * r / eps, 1.0)))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    noise = np.zeros(len(pts), bool)
    for i in range(len(pts)):
        e = eps * 2.0 ** band[i]
        core = (d <= e).sum(axis=1) >= min_samples
        noise[i] = not core[i] and not (core & (d[i] <= e)).any()
    return noise


def test_range_grown_eps_matches_its_definition_across_band_edges() -> None:
    rng = np.random.default_rng(3)
    centres = rng.normal(size=(40, 3))
    centres *= (
        np.r_[rng.uniform(1, 45, 34), 14.8, 15.2, 15.0, 29.7, 30.3, 30.0][:, None]
        / (np.linalg.norm(centres, axis=1)[:, None])
    )  # 0.3 m and 0.04 m per m: some blobs astride the band edges (15 m, 30 m); bands 0-3
    spread = 0.1 + 0.01 * np.linalg.norm(centres, axis=1)
    blobs = (centres[:, None] + rng.normal(size=(40, 30, 3)) * spread[:, None, None]).reshape(-1, 3)
    pts = np.vstack([blobs, rng.uniform(-45, 45, (300, 3))])
    ours = dbscan_noise(pts, 0.3, 6, eps_per_m=0.04)
    np.testing.assert_array_equal(ours, _brute_banded_noise(pts, 0.3, 6, 0.04))
    assert 0.05 < ours.mean() < 0.95
    assert not np.array_equal(ours, dbscan_noise(pts, 0.3, 6))  # the growth changes something


def test_range_grown_eps_keeps_a_far_wall_that_a_fixed_eps_calls_noise() -> None:
    """A 64 x 1024 LiDAR's returns on walls at 10 m and 40 m, plus scattered single returns."""
    pts, is_far, is_stray = lidar_walls()
    fixed = dbscan_noise(pts, 0.3, 10)
    grown = dbscan_noise(pts, 0.3, 10, eps_per_m=0.04)
    assert fixed[is_far].mean() > 0.9  # the study's eps: the far wall is "noise"
    assert grown[is_far].mean() < 0.05 and grown[~is_far & ~is_stray].mean() < 0.05
    assert grown[is_stray].mean() > 0.9  # stray returns are still noise
    keep = get_filter("dbscan", {"eps": 0.3, "min_samples": 10, "eps_per_m": 0.04})(Scan(0.0, pts))
    np.testing.assert_array_equal(keep, ~grown)


def brute_dbscan(pts: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    """DBSCAN from its definition: core points joined within eps, border points to the cluster
    of their nearest core point."""
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    core = (d <= eps).sum(axis=1) >= min_samples
    labels = np.full(len(pts), -1)
    cluster = 0
    for seed in np.flatnonzero(core):
        if labels[seed] >= 0:
            continue
        stack = [seed]
        labels[seed] = cluster
        while stack:
            i = stack.pop()
            for j in np.flatnonzero((d[i] <= eps) & core & (labels < 0)):
                labels[j] = cluster
                stack.append(j)
        cluster += 1
    for i in np.flatnonzero(~core):
        near = np.flatnonzero(core & (d[i] <= eps))
        if near.size:
            labels[i] = labels[near[np.argmin(d[i, near])]]
    return labels


@pytest.mark.parametrize("flat", [False, True])
def test_dbscan_labels_match_the_definition(flat: bool) -> None:
    rng = np.random.default_rng(4)
    centres = [(0, 0, 0), (2.5, 0, 0), (0, 2.5, 0), (2.5, 2.5, 0)]
    pts = np.vstack(
        [rng.normal(c, 0.35, (150, 3)) for c in centres] + [rng.uniform(-2, 5, (200, 3))]
    )
    if flat:
        pts[:, 2] = 0.0  # a 2D map
    for eps, min_samples in [(0.3, 5), (0.45, 8)]:
        got, want = dbscan_labels(pts, eps, min_samples), brute_dbscan(pts, eps, min_samples)
        np.testing.assert_array_equal(got < 0, want < 0)
        pairs = set(zip(got[got >= 0], want[want >= 0], strict=True))
        assert len(pairs) == len(set(got[got >= 0])) == len(set(want[want >= 0]))  # a bijection
