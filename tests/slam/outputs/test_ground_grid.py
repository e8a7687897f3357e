"""The top-down picture's grid: the mean per cell, its grey levels (matplotlib's "gray" colour
map of the values, worked out before matplotlib resamples the picture) and what a park costs."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from slam.outputs.ground_grid import GroundGrid, _grey
from slam.outputs.topdown import render_topdown


@pytest.mark.parametrize("value_range", [(0.0, 1.0), (-0.1, 0.7), (0.5, 0.5)])
def test_grey_levels_are_those_of_the_gray_colour_map(value_range: tuple[float, float]) -> None:
    values = np.random.default_rng(1).uniform(-0.2, 1.2, (300, 200))
    values[::7] = np.nan
    values[0, :7] = [0.0, 1.0, 0.5, 1 / 256, 255 / 256, 0.7, -0.1]  # on the levels' edges
    gray = plt.get_cmap("gray")
    expected = gray(plt.Normalize(*value_range)(np.ma.masked_invalid(values)), bytes=True)
    expected[np.isnan(values)] = (0, 0, 0, 255)  # opaque black, as the axes behind
    np.testing.assert_array_equal(_grey(values, *value_range), expected)


def _traced_peak(work) -> int:
    """The bytes Python and numpy allocate at most while `work()` runs, over what was held."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        work()
        return tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()


def test_a_whole_park_is_drawn_in_bounded_memory(tmp_path: Path) -> None:
    """A 600 m park at 0.1 m would be 6,000 cells a side: the picture's grid is capped at its
    pixels and drawn in float32 (2,048 cells a side in float64 took about 200 MB here)."""
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(0, 600, 2_000_000), rng.uniform(0, 400, 2_000_000)])
    points = np.column_stack([points, rng.normal(0, 0.1, len(points))])
    intensity = rng.uniform(0, 3000, len(points))
    pieces = [
        (points[k : k + 250_000], intensity[k : k + 250_000]) for k in range(0, 2_000_000, 250_000)
    ]
    path = tmp_path / "park.png"
    track = np.array([[10.0, 10.0], [590.0, 390.0]])
    peak = _traced_peak(lambda: render_topdown(path, lambda: pieces, track, title="park"))
    assert path.stat().st_size > 0
    assert peak < 100e6


def test_a_piece_of_the_map_costs_what_it_covers() -> None:
    """Adding a small piece to a large grid counts only the cells it reaches: a map drawn in
    pieces costs the pieces, not the grid, each time."""
    grid = GroundGrid((0.0, 1000.0), (0.0, 1000.0), 0.1)  # 10**8 cells
    xy = np.random.default_rng(4).uniform(400, 401, (1000, 2))
    peak = _traced_peak(lambda: grid.add(xy, np.ones(len(xy))))
    assert peak < 10_000_000  # a whole-grid count would be 800 MB
    assert grid.count.sum() == 1000
    np.testing.assert_array_equal(grid.total, grid.count)  # every value 1


def test_the_cells_hold_the_mean_of_their_points() -> None:
    grid = GroundGrid((0.0, 1.0), (0.0, 1.0), 0.5)
    grid.add(np.array([[0.1, 0.1], [0.2, 0.3], [0.9, 0.1], [1.5, 0.5]]), np.array([1, 3, 7, 9.0]))
    np.testing.assert_array_equal(grid.count.reshape(2, 2), [[2, 0], [1, 0]])  # the last is out
    np.testing.assert_array_equal(grid.total.reshape(2, 2), [[4, 0], [7, 0]])
