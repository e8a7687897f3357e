"""MapClosures place recognition: its matches' frames, and closures it finds where the estimate
has drifted past the search, still gated by the uncertainty."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config.loops import LoopAdvanced
from slam.config.odometry import OdometryAdvanced
from slam.graph.submaps import Submap
from slam.loops.place_recognition import PlaceMatch, place_matches
from slam.loops.search import LoopSearch, search_loops

pytest.importorskip("map_closures")

ANCHORS = [0, 10, 20, 30, 40, 50]  # submap 0 and 5 see the same place; 1-4 elsewhere


def _place(rng: np.random.Generator) -> np.ndarray:
    """Ground and trunks of varied size and height: a place with a distinctive density map."""
    parts = [np.c_[rng.uniform(-40, 40, (30000, 2)), rng.normal(0, 0.02, 30000)]]
    for _ in range(150):
        centre, radius, height = rng.uniform(-38, 38, 2), rng.uniform(0.3, 2.5), rng.uniform(0.5, 6)
        n = int(1500 * radius * height)
        angle, r = rng.uniform(0, 2 * np.pi, n), radius * np.sqrt(rng.uniform(0.7, 1, n))
        parts.append(np.c_[centre + np.c_[np.cos(angle), np.sin(angle)] * r[:, None],
                           rng.uniform(0, height, n)])  # fmt: skip
    return np.concatenate(parts)


def _pose(yaw_deg: float, x: float, y: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix()
    pose[:3, 3] = [x, y, 0.0]
    return pose


@pytest.fixture(scope="module")
def revisit() -> tuple[list[Submap], np.ndarray, list[PlaceMatch]]:
    """Six submaps, the last revisiting the first's place from `truth` (its pose in the first's
    frame), and MapClosures' matches among them."""
    rng = np.random.default_rng(3)
    place = _place(rng)
    truth = _pose(5.0, 4.0, -2.0)
    clouds = [place, *(_place(rng) for _ in range(4))]
    clouds.append((place - truth[:3, 3]) @ truth[:3, :3])  # the place seen from `truth`
    submaps = [Submap(a, a + 9, c, None) for a, c in zip(ANCHORS, clouds, strict=True)]
    return submaps, truth, place_matches(submaps, LoopAdvanced())


def _apart(relative: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    error = np.linalg.inv(truth) @ relative
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(error[:3, :3]).as_rotvec()))
    return float(np.linalg.norm(error[:2, 3])), float(angle)


def test_matches_give_the_later_submap_in_the_earlier_ones_frame(revisit) -> None:
    _, truth, matches = revisit
    assert [(m.i, m.j) for m in matches] == [(0, 50)]
    distance, angle = _apart(matches[0].relative, truth)
    assert distance < 0.6 and angle < 3.0  # a 0.5 m density grid, a fitted ground
    assert matches[0].inliers >= LoopAdvanced().place_min_inliers


def _search(submaps: list[Submap], sigma: float, place: list[PlaceMatch] | None) -> LoopSearch:
    """The last node estimated 30 m from where it is (drift), the elsewhere submaps far off."""
    poses = np.tile(np.eye(4), (51, 1, 1))
    for k, anchor in enumerate(ANCHORS[1:5], start=1):
        poses[anchor][:3, 3] = [1000.0 * k, 0.0, 0.0]
    poses[50] = _pose(5.0, 34.0, -2.0)
    covariance = np.diag([1e-4, 1e-4, (sigma / 10) ** 2, sigma**2, sigma**2, 0.01])
    anchors = np.arange(51, dtype=np.float64)
    return search_loops(
        submaps, poses, 10 * anchors, 10 * anchors, lambda i, j: covariance,
        LoopAdvanced(uncertainty_scale=1.0, max_hypotheses=4), OdometryAdvanced(), place=place,
    )  # fmt: skip


def test_a_match_past_the_search_radius_closes_the_loop(revisit) -> None:
    submaps, truth, matches = revisit
    search = _search(submaps, sigma=15.0, place=matches)
    assert [(c.i, c.j) for c in search.accepted] == [(0, 50)]
    distance, angle = _apart(search.accepted[0].relative, truth)
    assert distance < 0.05 and angle < 0.2  # verified by ICP: far finer than the match
    assert search.summary()["place_recognition"] == {"proposed": 1, "accepted": 1}
    # from the estimate alone the grid of starts around it does not reach the place
    alone = _search(submaps, sigma=15.0, place=None)
    assert not any(_apart(c.relative, truth)[0] < 1.0 for c in alone.accepted)
    assert alone.summary()["place_recognition"] is None


def test_a_match_the_uncertainty_does_not_allow_is_rejected(revisit) -> None:
    submaps, _, matches = revisit
    search = _search(submaps, sigma=1.0, place=matches)
    assert not search.accepted
    assert [(r.i, r.j, r.reason) for r in search.rejected] == [(0, 50, "beyond uncertainty")]
