from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from slam.study.tasks import highest_per_cell


def test_the_highest_point_per_cell_over_chunks_is_that_of_the_whole_map() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform([-5, -5, 0], [5, 5, 3], size=(4000, 3))
    move = (Rotation.from_euler("z", 30, degrees=True), np.array([100.0, -20.0, 1.0]))
    chunks = np.array_split(points, 7)
    best = highest_per_cell(iter(chunks), move, 0.5)
    moved = move[0].apply(points) + move[1]
    keys = [tuple(k) for k in np.floor(moved[:, :2] / 0.5).astype(int)]
    expected: dict[tuple[int, int], np.ndarray] = {}
    for key, p in zip(keys, moved, strict=True):
        if key not in expected or p[2] > expected[key][2]:
            expected[key] = p
    assert len(best) == len(expected)
    got = {tuple(np.floor(p[:2] / 0.5).astype(int)): p for p in best}
    for key, p in expected.items():
        np.testing.assert_allclose(got[key], p)
    assert highest_per_cell(iter([]), move, 0.5).shape == (0, 3)
