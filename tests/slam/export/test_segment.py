from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from slam.export import classes as cls
from slam.export.segment import SegmentConfig, classify, segment
from slam.export.synthetic import SyntheticMap, synthetic_park


def test_classes_of_a_synthetic_park(park: SyntheticMap) -> None:
    classes = classify(park.points, park.intensity)
    assert classes.dtype == np.uint8

    def share(truth: int, found: int | tuple[int, ...]) -> float:
        return float(np.isin(classes[park.truth == truth], found).mean())

    assert share(cls.GROUND, cls.GROUND) > 0.99
    assert share(cls.PANEL, cls.PANEL) > 0.98
    assert share(cls.POLE, cls.POLE) > 0.9
    assert share(cls.LOW_VEGETATION, cls.LOW_VEGETATION) > 0.9
    assert share(cls.MEDIUM_VEGETATION, cls.MEDIUM_VEGETATION) > 0.95
    # no vegetation or ground point is taken for structure
    grows = np.isin(park.truth, (*cls.VEGETATION, cls.GROUND))
    assert np.isin(classes[grows], (cls.PANEL, cls.POLE)).mean() < 0.002


def test_ground_model_follows_the_slope_across_tiles(park: SyntheticMap) -> None:
    result = segment(park.points, config=SegmentConfig(tile=10.0, margin=3.0))
    x, y = np.meshgrid(np.linspace(1, 28, 30), np.linspace(1, 18, 20))
    error = result.ground.at(x, y) - park.ground_at(x, y)
    assert np.sqrt(np.mean(error**2)) < 0.02
    assert np.isnan(result.ground.at(np.array([-50.0]), np.array([0.0])))[0]
    inside = np.all(park.points[:, :2] > 0.5, axis=1)  # at the edge no ground is under grass
    grass = (park.truth == cls.MEDIUM_VEGETATION) & inside
    truth_height = park.points[grass, 2] - park.ground_at(park.points[grass, 0], 0)
    assert np.abs(result.height[grass] - truth_height).max() < 0.1


def test_points_below_the_ground_are_unclassified(park: SyntheticMap) -> None:
    hole = np.array([[20.0, 2.0, park.slope * 20.0 - 1.0]])
    classes = classify(np.concatenate([park.points, hole]))
    assert classes[-1] == cls.UNCLASSIFIED


@pytest.mark.parametrize("with_intensity", [True, False])
def test_a_post_standing_alone_is_a_pole_and_a_fence_is_not(
    park: SyntheticMap, with_intensity: bool
) -> None:
    """A bright post in the open is a pole without a panel over it; a bright fence beside the
    park is not; by intensity as by geometry alone."""
    rng = np.random.default_rng(1)
    z = np.arange(0.2, 1.2, 0.05)
    post = np.c_[np.full(z.size, 25.0), np.full(z.size, 15.0), park.slope * 25.0 + z]
    fx, fz = np.meshgrid(np.arange(0.0, 30.0, 0.1), np.arange(0.2, 1.6, 0.1))
    fence = np.c_[fx.ravel(), np.full(fx.size, 19.5), park.slope * fx.ravel() + fz.ravel()]
    points = np.concatenate([park.points, post, fence])
    bright = rng.uniform(110, 190, len(post) + len(fence))
    classes = classify(points, np.r_[park.intensity, bright] if with_intensity else None)
    n = len(park.points)
    assert (classes[n : n + len(post)] == cls.POLE).all()
    assert not (classes[n + len(post) :] == cls.POLE).any()
    # the front poles stand in the grass, lower than it reaches around the back poles
    share = (classes[:n][park.truth == cls.POLE] == cls.POLE).mean()
    assert share > (0.9 if with_intensity else 0.5)


def test_the_tallest_blades_of_a_tuft_are_no_pole(park: SyntheticMap) -> None:
    """Three blades over the grass, spread up 0.4 m with gaps no post's points leave."""
    z = park.slope * 2.0 + np.array([0.75, 0.98, 1.12])
    tuft = np.c_[np.full(3, 2.0), np.full(3, 10.0), z]
    classes = classify(np.concatenate([park.points, tuft]))
    assert not (classes[-3:] == cls.POLE).any()


def _poles_and_tables_found(park: SyntheticMap, intensity: np.ndarray | None) -> None:
    """Every pole of `park` is found where it stands, and nothing else; its tables are whole."""
    classes = classify(park.points, intensity)
    assert (classes[park.truth == cls.PANEL] == cls.PANEL).mean() > 0.98
    grows = np.isin(park.truth, (*cls.VEGETATION, cls.GROUND))
    assert (classes[grows] == cls.PANEL).mean() < 0.002
    truth = park.points[park.truth == cls.POLE, :2]
    groups = np.unique(np.round(truth * 2), axis=0, return_inverse=True)[1].ravel()
    axes = np.array([truth[groups == k].mean(axis=0) for k in range(groups.max() + 1)])
    assert len(axes) == 12
    found = park.points[classes == cls.POLE, :2]
    to_axis = cKDTree(axes).query(found)[0]
    assert to_axis.max() < 0.1  # no pole point away from a pole
    hits = np.bincount(cKDTree(axes).query(found)[1], minlength=len(axes))
    assert (hits >= 8).all()  # each pole found


@pytest.mark.parametrize("variant", ["none", "x0.01", "x2.5", "range falloff"])
def test_poles_and_tables_without_a_calibrated_intensity(variant: str) -> None:
    """Poles and tables from a map without intensity, with another sensor's scale, and with a
    signal that falls with the square of the range from a path along the corridor."""
    park = synthetic_park(grass_height=0.3)
    scale = {"x0.01": 0.01, "x2.5": 2.5}
    if variant == "none":
        intensity = None
    elif variant in scale:
        intensity = park.intensity * scale[variant]
    else:
        reach = np.hypot(park.points[:, 1] - 9.0, park.points[:, 2] - 1.5)
        intensity = park.intensity * (3.0 / np.maximum(reach, 0.5)) ** 2
    _poles_and_tables_found(park, intensity)


def test_grass_lows_far_from_the_path_are_not_taken_for_the_ground() -> None:
    """Ground seen along a strip only; beyond it, 20 m of grass whose lowest returns are blades
    at random heights: the DTM there continues the ground, not the blades."""
    rng = np.random.default_rng(2)
    gx, gy = np.meshgrid(np.arange(0, 40, 0.1), np.arange(0, 4, 0.1))
    strip = np.c_[gx.ravel(), gy.ravel(), 0.02 * gx.ravel() + rng.normal(0, 0.01, gx.size)]
    n = 40 * 20 * 40  # ten blades a 0.5 m cell
    blades = np.c_[rng.uniform(0, 40, n), rng.uniform(4, 24, n), rng.uniform(0.3, 1.2, n)]
    blades[:, 2] += 0.02 * blades[:, 0]
    result = segment(np.concatenate([strip, blades]))
    x, y = np.meshgrid(np.linspace(2, 38, 10), np.linspace(8, 20, 5))
    assert np.abs(result.ground.at(x, y) - 0.02 * x).max() < 0.05


def test_a_bright_rail_under_a_panel_is_a_rail_and_its_poles_stay_poles(park: SyntheticMap) -> None:
    s = 0.3  # m up the panel's slope: over the front poles of the first row
    x = np.arange(5.0, 17.0, 0.1)
    y = np.full(x.size, 4.0 + s * np.cos(np.deg2rad(25.0)))
    z = park.slope * x + 0.8 + s * np.sin(np.deg2rad(25.0)) - 0.08
    rail = np.c_[x, y, z]
    classes = classify(
        np.concatenate([park.points, rail]), np.r_[park.intensity, np.full(x.size, 130.0)]
    )
    assert (classes[len(park.points) :] == cls.RAIL).mean() > 0.9
    assert (classes[: len(park.points)][park.truth == cls.POLE] == cls.POLE).mean() > 0.9
