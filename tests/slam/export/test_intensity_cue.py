from __future__ import annotations

import numpy as np
import pytest

from slam.export.intensity_cue import split_from_grass


def _samples(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grass, glass and steel intensities as a calibrated sensor reports them."""
    rng = np.random.default_rng(seed)
    grass = rng.lognormal(np.log(70.0), 0.15, 5000)
    glass = rng.lognormal(np.log(12.0), 0.15, 300)
    steel = rng.lognormal(np.log(150.0), 0.15, 40)
    return grass, glass, steel


@pytest.mark.parametrize("scale", [0.01, 1.0, 2.5, 300.0])
def test_the_split_lies_between_the_materials_at_any_scale(scale: float) -> None:
    grass, glass, steel = _samples()
    dark = split_from_grass(grass * scale, glass * scale, darker=True)
    bright = split_from_grass(grass * scale, steel * scale, darker=False)
    assert dark is not None and bright is not None
    assert np.sqrt(12.0 * 70.0) * 0.85 < dark / scale < np.sqrt(12.0 * 70.0) * 1.15
    assert np.sqrt(150.0 * 70.0) * 0.85 < bright / scale < np.sqrt(150.0 * 70.0) * 1.15


def test_sheets_that_are_half_grass_still_split_off_their_glass() -> None:
    grass, glass, _ = _samples()
    sheets = np.r_[glass, grass[:300]]  # grass tops seen as a sheet far from the path
    dark = split_from_grass(grass, sheets, darker=True)
    assert dark is not None and 20.0 < dark < 40.0


def test_no_split_where_the_intensity_does_not_tell_the_materials_apart() -> None:
    grass, _, _ = _samples()
    rng = np.random.default_rng(3)
    alike = rng.lognormal(np.log(65.0), 0.15, 300)  # sheets as bright as the grass
    assert split_from_grass(grass, alike, darker=True) is None
    assert split_from_grass(grass, grass[:300] * 1.2, darker=False) is None
    assert split_from_grass(np.zeros(100), np.zeros(50), darker=True) is None
    assert split_from_grass(grass, grass[:5] * 0.1, darker=True) is None  # too few to judge
