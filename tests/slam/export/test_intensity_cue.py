from __future__ import annotations

import numpy as np
import pytest

from slam.export.intensity_cue import relative_to_grass, split_from_grass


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


def test_relative_to_the_grass_a_range_falloff_cancels() -> None:
    """Grass over 30 m with glass and steel in it, their signal falling with the square of the
    range from a path at x = 0: raw, the materials overlap; relative to the grass, they part."""
    rng = np.random.default_rng(4)
    grass_xy = np.c_[rng.uniform(0.5, 30, 20000), rng.uniform(0, 10, 20000)]
    glass_xy = np.c_[rng.uniform(0.5, 30, 2000), rng.uniform(4, 6, 2000)]
    steel_xy = np.c_[np.repeat(np.arange(1.0, 30.0, 4.0), 20), np.full(160, 5.0)]
    xy = np.concatenate([grass_xy, glass_xy, steel_xy])
    reflect = np.r_[np.full(20000, 70.0), np.full(2000, 12.0), np.full(160, 150.0)]
    intensity = reflect * rng.lognormal(0.0, 0.1, len(xy)) / np.maximum(xy[:, 0], 0.5) ** 2
    grass = np.arange(20000)
    glass, steel = np.arange(20000, 22000), np.arange(22000, 22160)
    assert split_from_grass(intensity[grass], intensity[glass], darker=True) is None
    relative = relative_to_grass(xy, intensity, grass, 2.0)
    assert relative is not None
    dark = split_from_grass(relative[grass], relative[glass], darker=True)
    bright = split_from_grass(relative[grass], relative[steel], darker=False)
    assert dark is not None and 0.3 < dark < 0.55  # sqrt(12 / 70) = 0.41
    assert bright is not None and 1.2 < bright < 1.8  # sqrt(150 / 70) = 1.46
    assert relative_to_grass(xy, intensity, grass[:5], 2.0) is None
