"""The pairing grid answers as a k-d tree's bounded query does: the same distances and the same
points, inside its box, outside it, and where nothing is near."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from slam.geometry.nearest_grid import MAX_CELLS, NearestGrid


@pytest.mark.parametrize("cell", [0.3, 0.5, 1.0])
@pytest.mark.parametrize("bound", [0.2, 0.6, 1.5])
def test_it_finds_what_a_kd_tree_finds(cell: float, bound: float) -> None:
    rng = np.random.default_rng(int(cell * 10 + bound * 100))
    surface = np.column_stack([rng.uniform(0, 20, (4000, 2)), rng.normal(0, 0.05, 4000)])
    clumps = rng.normal(0, 0.4, (2000, 3)) + rng.uniform(0, 20, (2000, 1)) * [1, 0.5, 0.1]
    points = np.vstack([surface, clumps])
    # near the points, between them, and outside the grid's box on every side
    queries = np.vstack(
        [
            points[rng.choice(len(points), 1500)] + rng.normal(0, 0.3, (1500, 3)),
            rng.uniform(-3, 23, (1500, 3)),
        ]
    )
    grid = NearestGrid(points, cell)
    theirs = cKDTree(points).query(queries, distance_upper_bound=bound)
    ours = grid.query(queries, bound)
    found = np.isfinite(theirs[0])
    assert 0 < found.sum() < len(queries)  # both kinds of answer are asked for
    np.testing.assert_array_equal(np.isfinite(ours[0]), found)
    np.testing.assert_allclose(ours[0][found], theirs[0][found], rtol=1e-12)
    np.testing.assert_array_equal(ours[1], theirs[1])  # len(points) where none is near


def test_a_bound_is_strict_as_the_trees() -> None:
    grid = NearestGrid(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 0.5)
    distance, nearest = grid.query(np.array([[1.0, 0.0, 0.0], [0.5, 0.0, 0.0]]), 1.0)
    assert distance[0] == np.inf and nearest[0] == 2
    assert distance[1] == 0.5 and nearest[1] == 0


def test_a_box_too_wide_for_the_grid_says_so() -> None:
    side = 1.1 * MAX_CELLS ** (1 / 3)
    assert not NearestGrid.fits(np.array([[0.0, 0.0, 0.0], [side, side, side]]), 1.0)
    assert NearestGrid.fits(np.array([[0.0, 0.0, 0.0], [50.0, 50.0, 10.0]]), 0.5)
