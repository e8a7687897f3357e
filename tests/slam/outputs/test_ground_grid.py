"""The top-down picture's grey levels are matplotlib's "gray" colour map of the values, worked
out before matplotlib resamples the picture."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from slam.outputs.ground_grid import _grey


@pytest.mark.parametrize("value_range", [(0.0, 1.0), (-0.1, 0.7), (0.5, 0.5)])
def test_grey_levels_are_those_of_the_gray_colour_map(value_range: tuple[float, float]) -> None:
    values = np.random.default_rng(1).uniform(-0.2, 1.2, (300, 200))
    values[::7] = np.nan
    values[0, :7] = [0.0, 1.0, 0.5, 1 / 256, 255 / 256, 0.7, -0.1]  # on the levels' edges
    gray = plt.get_cmap("gray")
    expected = gray(plt.Normalize(*value_range)(np.ma.masked_invalid(values)), bytes=True)
    np.testing.assert_array_equal(_grey(values, *value_range), expected)
